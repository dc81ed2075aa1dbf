//! JSON schemas of the bus messages, generated from the bus-schema field tables (the same
//! tables that feed the schema fingerprint, so a schema cannot drift from its struct). The
//! live view sends JSON with these; recordings use CDR ([`crate::cdr`]).

use sailbench_bus_schema::{FieldInfo, TopicInfo, TOPIC_SLOTS};
use serde_json::{json, Map, Value};

/// Schema encoding of the live view's channels (their messages are JSON).
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";

fn number(ty: &str, doc: &str) -> Value {
    let kind = match ty {
        "f32" | "f64" => "number",
        "bool" => "boolean",
        _ => "integer",
    };
    json!({ "type": kind, "description": doc })
}

/// A fixed array type as the field tables write it, `[f32;3]` or `[u64;TOPIC_SLOTS]` (spaces
/// removed): its element type and length (0 when the length does not parse).
pub(crate) fn fixed_array(ty: &str) -> Option<(&str, usize)> {
    let inner = ty.strip_prefix('[')?.strip_suffix(']')?;
    let (elem, len) = inner.split_once(';')?;
    let n = if len == "TOPIC_SLOTS" {
        TOPIC_SLOTS
    } else {
        len.parse().unwrap_or(0)
    };
    Some((elem, n))
}

fn field_schema(f: &FieldInfo) -> Value {
    let ty = f.ty.replace(' ', "");
    if ty == "Header" {
        return json!({
            "type": "object",
            "description": f.doc,
            "properties": {
                "time_ns": number("u64", "sim time of the publishing step, ns"),
                "seq": number("u64", "per-publisher sequence number"),
                "source": number("u32", "publishing node id"),
            },
            "required": ["time_ns", "seq", "source"],
        });
    }
    if let Some((elem, n)) = fixed_array(&ty) {
        return json!({
            "type": "array",
            "description": f.doc,
            "items": number(elem, ""),
            "minItems": n,
            "maxItems": n,
        });
    }
    number(&ty, f.doc)
}

/// The JSON schema of a topic's message: an object with one property per field.
pub fn json_schema(topic: &TopicInfo) -> Value {
    let mut props = Map::new();
    for f in topic.fields {
        props.insert(f.name.to_string(), field_schema(f));
    }
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": topic.type_name,
        "description": topic.doc,
        "type": "object",
        "properties": props,
        "required": topic.fields.iter().map(|f| f.name).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus_schema::TOPICS;

    #[test]
    fn every_field_gets_a_type() {
        for t in TOPICS {
            let s = json_schema(t);
            for f in t.fields {
                let p = &s["properties"][f.name];
                assert!(p["type"].is_string(), "{}.{}: {p}", t.name, f.name);
                if p["type"] == "array" {
                    assert!(
                        p["minItems"].as_u64().unwrap_or(0) > 0,
                        "{}.{}",
                        t.name,
                        f.name
                    );
                }
            }
        }
    }
}
