//! The payload encoding of recordings: CDR (little-endian, as ROS 2 writes it) with a
//! `ros2msg` schema per channel, both generated from the bus-schema field tables.
//!
//! Why CDR and not JSON: Foxglove and the official MCAP readers decode `ros2msg`/`cdr`
//! channels natively, like JSON ones, but a CDR message is the struct's fields one after the
//! other (each aligned to its size), about a third of its JSON text, and writing it is a
//! copy per field instead of number formatting: in `sailbench bench record` JSON encoding and
//! compressing its text were most of what recording cost (BENCHMARKS.md). Recordings made
//! before, with JSON payloads, still read: [`decode`] goes by the channel's encoding.

use byteorder::LittleEndian;
use sailbench_bus_schema::{dispatch_topic, FieldInfo, Message, Topic, TopicInfo};

/// Message encoding of recorded channels.
pub const MESSAGE_ENCODING: &str = "cdr";
/// Schema encoding of recorded channels.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// The message encoding of recordings made before CDR (still read).
pub const JSON_MESSAGE_ENCODING: &str = "json";

/// The CDR encapsulation header: representation CDR_LE, options 0.
const ENCAPSULATION: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// The ROS 2 package the message types are named in.
const PACKAGE: &str = "sailbench_msgs";

/// The line ROS 2 puts between a message definition and each type it depends on.
const SEPARATOR: &str =
    "================================================================================";

/// `sailbench::TruePose` as the ROS 2 type `sailbench_msgs/msg/TruePose`.
pub fn schema_name(topic: &TopicInfo) -> String {
    let short = topic
        .type_name
        .rsplit("::")
        .next()
        .unwrap_or(topic.type_name);
    format!("{PACKAGE}/msg/{short}")
}

/// The ROS 2 primitive of a bus-schema scalar type.
fn primitive(ty: &str) -> Option<&'static str> {
    Some(match ty {
        "bool" => "bool",
        "i8" => "int8",
        "u8" => "uint8",
        "u16" => "uint16",
        "i16" => "int16",
        "u32" => "uint32",
        "i32" => "int32",
        "u64" => "uint64",
        "i64" => "int64",
        "f32" => "float32",
        "f64" => "float64",
        _ => return None,
    })
}

/// One field as a `.msg` line, e.g. `float64 x_m` or `uint64[32] published`.
fn field_line(f: &FieldInfo) -> Result<String, String> {
    let ty = f.ty.replace(' ', "");
    if ty == "Header" {
        return Ok(format!("{PACKAGE}/Header {}", f.name));
    }
    if let Some((elem, n)) = crate::schema::fixed_array(&ty) {
        if let (Some(p), true) = (primitive(elem), n > 0) {
            return Ok(format!("{p}[{n}] {}", f.name));
        }
    }
    primitive(&ty)
        .map(|p| format!("{p} {}", f.name))
        .ok_or_else(|| {
            format!(
                "field '{}' has type '{}', which has no ros2msg form",
                f.name, f.ty
            )
        })
}

/// The `ros2msg` schema of a topic's message: its `.msg` definition, then the header's, as
/// ROS 2 concatenates a type and its dependencies.
pub fn ros2msg_schema(topic: &TopicInfo) -> Result<String, String> {
    let mut out = String::new();
    for f in topic.fields {
        out.push_str(&field_line(f)?);
        out.push('\n');
    }
    out.push_str(SEPARATOR);
    out.push('\n');
    out.push_str(&format!("MSG: {PACKAGE}/Header\n"));
    // The fields of `sailbench_bus_schema::Header`, in its declaration order.
    out.push_str("uint64 time_ns\nuint64 seq\nuint32 source\n");
    Ok(out)
}

/// Appends the CDR encoding of `m` (encapsulation header first) to `out`.
pub fn encode<M: Message>(m: &M, out: &mut Vec<u8>) -> Result<(), String> {
    out.extend_from_slice(&ENCAPSULATION);
    // Alignment counts from the end of the encapsulation header: the serializer counts from
    // where it starts writing.
    cdr_encoding::to_writer::<M, LittleEndian, _>(&mut *out, m).map_err(|e| e.to_string())
}

/// Decodes a CDR payload written by [`encode`]: the encapsulation header must say CDR_LE and
/// the body must be exactly one message, with nothing left over.
pub fn decode_cdr<M: Message>(data: &[u8]) -> Result<M, String> {
    let Some((head, body)) = data.split_first_chunk::<4>() else {
        return Err(format!(
            "payload of {} bytes is shorter than the 4-byte CDR header",
            data.len()
        ));
    };
    if *head != ENCAPSULATION {
        return Err(format!(
            "CDR header {head:02x?}, expected {ENCAPSULATION:02x?} (little-endian CDR)"
        ));
    }
    let (m, used) = cdr_encoding::from_bytes::<M, LittleEndian>(body).map_err(|e| e.to_string())?;
    if used != body.len() {
        return Err(format!(
            "{} bytes after the message (of {} bytes)",
            body.len() - used,
            used
        ));
    }
    Ok(m)
}

/// Decodes a payload of a channel with message encoding `encoding` (`cdr`, or `json` in
/// older recordings).
pub fn decode<M: Message>(encoding: &str, data: &[u8]) -> Result<M, String> {
    match encoding {
        MESSAGE_ENCODING => decode_cdr(data),
        JSON_MESSAGE_ENCODING => serde_json::from_slice(data).map_err(|e| e.to_string()),
        other => Err(format!(
            "message encoding '{other}', expected '{MESSAGE_ENCODING}' or '{JSON_MESSAGE_ENCODING}'"
        )),
    }
}

fn json_of<M: Message>(
    _: Topic<M>,
    encoding: &str,
    data: &[u8],
) -> Result<serde_json::Value, String> {
    let m: M = decode(encoding, data)?;
    serde_json::to_value(m).map_err(|e| e.to_string())
}

/// A recorded payload of `topic` as a JSON value (the message's fields by name), whatever
/// its encoding: what CSV export and people read.
pub fn payload_json(topic: &str, encoding: &str, data: &[u8]) -> Result<serde_json::Value, String> {
    let t = sailbench_bus_schema::topic_by_name(topic)
        .ok_or_else(|| format!("topic '{topic}' is not in this build's schema"))?;
    dispatch_topic!(t.index, |typed| json_of(typed, encoding, data))
        .unwrap_or_else(|| Err(format!("topic '{topic}' has no message type")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus_schema::{TruePose, POSE, TOPICS};

    #[test]
    fn every_topic_has_a_ros2msg_schema_naming_each_field() {
        for t in TOPICS {
            let s = ros2msg_schema(t).unwrap_or_else(|e| panic!("{}: {e}", t.name));
            let own: Vec<&str> = s.split(SEPARATOR).next().unwrap().lines().collect();
            assert_eq!(own.len(), t.fields.len(), "{}", t.name);
            for (line, f) in own.iter().zip(t.fields) {
                assert!(
                    line.ends_with(&format!(" {}", f.name)),
                    "{}: {line}",
                    t.name
                );
            }
            assert!(schema_name(t).starts_with("sailbench_msgs/msg/"));
        }
    }

    #[test]
    fn a_pose_round_trips_and_damage_is_named() {
        let mut p = TruePose::default();
        p.header.time_ns = 20_000_000;
        p.header.seq = 7;
        p.x_m = 1.25;
        p.heading_deg = -33.5;
        let mut b = Vec::new();
        encode(&p, &mut b).unwrap();
        assert_eq!(&b[..4], &ENCAPSULATION);
        // header: two u64 and a u32, then f64 x_m aligned to 8 (4 padding bytes).
        assert_eq!(u64::from_le_bytes(b[4..12].try_into().unwrap()), 20_000_000);
        assert_eq!(f64::from_le_bytes(b[28..36].try_into().unwrap()), 1.25);
        assert_eq!(decode_cdr::<TruePose>(&b).unwrap(), p);
        let v = payload_json(POSE.name(), MESSAGE_ENCODING, &b).unwrap();
        assert_eq!(v["header"]["seq"], 7);
        assert_eq!(v["x_m"], 1.25);

        let short = decode_cdr::<TruePose>(&b[..b.len() - 1]).unwrap_err();
        assert!(!short.is_empty());
        let mut long = b.clone();
        long.push(0);
        assert!(decode_cdr::<TruePose>(&long)
            .unwrap_err()
            .contains("1 bytes after"));
        let mut big_endian = b.clone();
        big_endian[1] = 0x00;
        assert!(decode_cdr::<TruePose>(&big_endian)
            .unwrap_err()
            .contains("CDR header"));
        assert!(decode_cdr::<TruePose>(&b[..3])
            .unwrap_err()
            .contains("shorter"));
        assert!(decode::<TruePose>("protobuf", &b)
            .unwrap_err()
            .contains("'protobuf'"));
    }

    #[test]
    fn older_json_payloads_still_decode() {
        let p = TruePose {
            x_m: 2.0,
            ..TruePose::default()
        };
        let json = serde_json::to_vec(&p).unwrap();
        assert_eq!(decode::<TruePose>(JSON_MESSAGE_ENCODING, &json).unwrap(), p);
    }
}
