//! A minimal ROS 2 `.msg` parser and CDR decoder written from the ROS 2 interface definition
//! and the OMG CDR rules (little-endian encapsulation, each primitive aligned to its size
//! from the end of the 4-byte encapsulation header, fixed arrays without a length), for the
//! tests: it shares no code with the recorder's encoder, so a payload it decodes against the
//! file's own schema text is what Foxglove's ros2msg decoder will read.
#![allow(dead_code)]

use std::collections::BTreeMap;

use serde_json::{Map, Value};

const SEPARATOR: &str =
    "================================================================================";

/// One field: type name, fixed array length (if any), field name.
#[derive(Debug, Clone)]
pub struct Field {
    pub ty: String,
    pub len: Option<usize>,
    pub name: String,
}

/// A parsed schema: the top-level type's fields and its dependencies by name.
#[derive(Debug, Clone)]
pub struct Schema {
    pub fields: Vec<Field>,
    pub types: BTreeMap<String, Vec<Field>>,
}

fn parse_fields(text: &str) -> Result<Vec<Field>, String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut parts = line.split_whitespace();
        let (Some(ty), Some(name), None) = (parts.next(), parts.next(), parts.next()) else {
            return Err(format!("line '{line}' is not 'type name'"));
        };
        if !name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
            || !name.starts_with(|c: char| c.is_ascii_lowercase())
            || name.ends_with('_')
            || name.contains("__")
        {
            return Err(format!("field name '{name}' is not a ROS 2 field name"));
        }
        let (ty, len) = match ty.split_once('[') {
            Some((t, rest)) => {
                let n = rest
                    .strip_suffix(']')
                    .and_then(|n| n.parse().ok())
                    .ok_or_else(|| format!("'{ty}' is not a fixed-size array"))?;
                (t.to_string(), Some(n))
            }
            None => (ty.to_string(), None),
        };
        out.push(Field {
            ty,
            len,
            name: name.to_string(),
        });
    }
    Ok(out)
}

/// Parses a `ros2msg` schema: the type's definition, then `MSG: pkg/Type` sections.
pub fn parse(text: &str) -> Result<Schema, String> {
    let mut sections = text.split(SEPARATOR);
    let fields = parse_fields(sections.next().unwrap_or(""))?;
    let mut types = BTreeMap::new();
    for s in sections {
        let s = s.trim_start_matches('\n');
        let (head, body) = s.split_once('\n').unwrap_or((s, ""));
        let name = head
            .strip_prefix("MSG: ")
            .ok_or_else(|| format!("dependency section starts with '{head}'"))?;
        types.insert(name.trim().to_string(), parse_fields(body)?);
    }
    Ok(Schema { fields, types })
}

struct Cur<'a> {
    b: &'a [u8],
    at: usize,
}

impl Cur<'_> {
    fn take(&mut self, n: usize, align: bool) -> Result<&[u8], String> {
        if align {
            self.at = self.at.div_ceil(n) * n;
        }
        let end = self.at.checked_add(n).filter(|e| *e <= self.b.len());
        let end = end.ok_or_else(|| format!("payload ends at {} of {n} more bytes", self.at))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
}

fn primitive(c: &mut Cur, ty: &str) -> Result<Value, String> {
    macro_rules! num {
        ($t:ty) => {{
            let n = std::mem::size_of::<$t>();
            let s = c.take(n, true)?;
            <$t>::from_le_bytes(s.try_into().unwrap())
        }};
    }
    Ok(match ty {
        "bool" => match c.take(1, false)?[0] {
            0 => Value::Bool(false),
            1 => Value::Bool(true),
            x => return Err(format!("bool byte {x}")),
        },
        "int8" => Value::from(num!(i8)),
        "uint8" | "byte" => Value::from(num!(u8)),
        "int16" => Value::from(num!(i16)),
        "uint16" => Value::from(num!(u16)),
        "int32" => Value::from(num!(i32)),
        "uint32" => Value::from(num!(u32)),
        "int64" => Value::from(num!(i64)),
        "uint64" => Value::from(num!(u64)),
        "float32" => Value::from(num!(f32)),
        "float64" => Value::from(num!(f64)),
        other => return Err(format!("type '{other}' is not a primitive")),
    })
}

fn decode_fields(c: &mut Cur, fields: &[Field], s: &Schema) -> Result<Value, String> {
    let mut obj = Map::new();
    for f in fields {
        let one = |c: &mut Cur| -> Result<Value, String> {
            if let Some(dep) = s.types.get(&f.ty) {
                decode_fields(c, dep, s)
            } else {
                primitive(c, &f.ty)
            }
        };
        let v = match f.len {
            None => one(c)?,
            Some(n) => Value::Array((0..n).map(|_| one(c)).collect::<Result<_, _>>()?),
        };
        obj.insert(f.name.clone(), v);
    }
    Ok(Value::Object(obj))
}

/// Decodes a little-endian CDR payload by `schema`; every byte must be used.
pub fn decode(schema: &Schema, payload: &[u8]) -> Result<Value, String> {
    let (head, body) = payload
        .split_first_chunk::<4>()
        .ok_or("payload shorter than the encapsulation header")?;
    if head[..2] != [0x00, 0x01] {
        return Err(format!("encapsulation {head:02x?} is not CDR_LE"));
    }
    let mut c = Cur { b: body, at: 0 };
    let v = decode_fields(&mut c, &schema.fields, schema)?;
    if c.at != body.len() {
        return Err(format!(
            "{} bytes left after the message",
            body.len() - c.at
        ));
    }
    Ok(v)
}
