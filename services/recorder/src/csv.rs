//! One topic of a recording as CSV: a header of field names, one row per message.

use std::io::Write;

use serde_json::Value;

use crate::read::Recording;

/// Why an export failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The topic is not in the recording.
    #[error("topic '{topic}' is not in the recording (it has: {have})")]
    NoTopic {
        /// Topic asked for.
        topic: String,
        /// Topics the file has.
        have: String,
    },
    /// A payload is not a JSON object.
    #[error("topic '{topic}', message {index}: payload is not a JSON object: {reason}")]
    Payload {
        /// Topic.
        topic: String,
        /// Index among the topic's messages.
        index: usize,
        /// What is wrong.
        reason: String,
    },
    /// Writing failed.
    #[error("cannot write the CSV: {0}")]
    Io(#[from] std::io::Error),
}

/// Flattens a JSON value into (column, text) pairs: nested objects as `a.b`, arrays as
/// `a[i]`. Numbers are written as serde_json writes them (shortest round-trip form).
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(map) => {
            for (k, x) in map {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, x, out);
            }
        }
        Value::Array(items) => {
            for (i, x) in items.iter().enumerate() {
                flatten(&format!("{prefix}[{i}]"), x, out);
            }
        }
        Value::String(s) => out.push((
            prefix.to_string(),
            format!("\"{}\"", s.replace('"', "\"\"")),
        )),
        Value::Null => out.push((prefix.to_string(), String::new())),
        other => out.push((prefix.to_string(), other.to_string())),
    }
}

/// Writes the messages of `topic` as CSV to `out`; returns the number of rows. The first
/// column is the log time in ns; the others are the message's fields in schema order.
pub fn export_csv(rec: &Recording, topic: &str, out: &mut dyn Write) -> Result<usize, ExportError> {
    if rec.channel(topic).is_none() {
        return Err(ExportError::NoTopic {
            topic: topic.to_string(),
            have: rec
                .channels
                .values()
                .map(|c| c.topic.as_str())
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    let encoding = rec
        .channel(topic)
        .map_or("", |c| c.message_encoding.as_str());
    let mut header: Option<Vec<String>> = None;
    let mut rows = 0;
    for (index, m) in rec.topic_messages(topic).enumerate() {
        let bad = |reason: String| ExportError::Payload {
            topic: topic.to_string(),
            index,
            reason,
        };
        // serde_json keeps object keys in insertion order only with `preserve_order`; the
        // schema order is taken from the bus-schema field table instead.
        let v: Value = crate::cdr::payload_json(topic, encoding, &m.data).map_err(bad)?;
        if !v.is_object() {
            return Err(bad("not an object".into()));
        }
        let mut cells = Vec::new();
        let ordered = ordered(topic, &v);
        for (k, x) in &ordered {
            flatten(k, x, &mut cells);
        }
        let names: Vec<String> = cells.iter().map(|(k, _)| k.clone()).collect();
        match &header {
            None => {
                writeln!(out, "log_time_ns,{}", names.join(","))?;
                header = Some(names);
            }
            Some(h) if *h != names => {
                return Err(bad(format!(
                    "fields {names:?} differ from the first message's"
                )));
            }
            Some(_) => {}
        }
        let vals: Vec<&str> = cells.iter().map(|(_, v)| v.as_str()).collect();
        writeln!(out, "{},{}", m.log_time, vals.join(","))?;
        rows += 1;
    }
    if header.is_none() {
        // No messages: still a header, from the schema.
        let names: Vec<&str> = sailbench_bus_schema::topic_by_name(topic)
            .map(|t| t.fields.iter().map(|f| f.name).collect())
            .unwrap_or_default();
        writeln!(out, "log_time_ns,{}", names.join(","))?;
    }
    Ok(rows)
}

/// The top-level fields of `v` in the schema's order (then any unknown ones by name).
fn ordered<'a>(topic: &str, v: &'a Value) -> Vec<(String, &'a Value)> {
    let Some(map) = v.as_object() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Some(t) = sailbench_bus_schema::topic_by_name(topic) {
        for f in t.fields {
            if let Some(x) = map.get(f.name) {
                out.push((f.name.to_string(), x));
            }
        }
    }
    for (k, x) in map {
        if !out.iter().any(|(n, _)| n == k) {
            out.push((k.clone(), x));
        }
    }
    out
}
