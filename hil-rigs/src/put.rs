//! The message of `sailbench put`, read from JSON strictly: every field the message type has
//! and no other (a misspelt `rigth_duty` is an error, not a field silently left at 0), the
//! header optional, and every command value inside the range the boat's hardware takes, by
//! the hardware layer's own definitions ([`MOTOR_DUTY_RANGE`], [`RUDDER_LIMIT_DEG`],
//! [`SAIL_LIMIT_DEG`]): the devices would clip an out-of-range command without a word.

use std::ops::RangeInclusive;

use sailbench_bus_schema::{Message, MotorCommand, RudderCommand, SailCommand};
use sailbench_hal::{MOTOR_DUTY_RANGE, RUDDER_LIMIT_DEG, SAIL_LIMIT_DEG};
use serde_json::{Map, Value};

/// Why a JSON text does not make the message.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PutMessageError {
    /// Not JSON, or not an object.
    #[error("{topic}: the message is not a JSON object: {reason}")]
    NotAnObject {
        /// Topic name.
        topic: String,
        /// What is wrong.
        reason: String,
    },
    /// A field the message type does not have.
    #[error("{topic}: unknown field `{field}`; a {type_name} has {expected}")]
    UnknownField {
        /// Topic name.
        topic: String,
        /// The field, with its path (`header.x`).
        field: String,
        /// The message type.
        type_name: String,
        /// The fields it has.
        expected: String,
    },
    /// A value outside what the hardware takes.
    #[error("{topic}: `{field}` = {value} is out of range; expected {expected}")]
    OutOfRange {
        /// Topic name.
        topic: String,
        /// The field.
        field: String,
        /// The value as given.
        value: String,
        /// The range, and whose it is.
        expected: String,
    },
    /// The fields do not make the type (a missing field, a wrong type).
    #[error("{topic}: the JSON does not make a {type_name}: {reason}")]
    Shape {
        /// Topic name.
        topic: String,
        /// The message type.
        type_name: String,
        /// serde's words.
        reason: String,
    },
}

/// The fields of the header, as serde names them.
const HEADER_FIELDS: [&str; 3] = ["time_ns", "seq", "source"];

/// The range a command field must lie in and whose range it is, when it has one.
fn field_range(type_name: &str, field: &str) -> Option<(RangeInclusive<f64>, &'static str)> {
    match (type_name, field) {
        (MotorCommand::TYPE_NAME, "left_duty" | "right_duty") => {
            Some((MOTOR_DUTY_RANGE, "the motors' duty range"))
        }
        (RudderCommand::TYPE_NAME, "left_deg" | "right_deg") => Some((
            -RUDDER_LIMIT_DEG..=RUDDER_LIMIT_DEG,
            "the rudders' mechanical limit",
        )),
        (SailCommand::TYPE_NAME, "angle_deg") => {
            Some((-SAIL_LIMIT_DEG..=SAIL_LIMIT_DEG, "the sail servo's range"))
        }
        _ => None,
    }
}

/// Names outside `known` among `obj`'s keys, the first one (with `prefix`).
fn unknown_key(obj: &Map<String, Value>, known: &[&str], prefix: &str) -> Option<String> {
    obj.keys()
        .find(|k| !known.contains(&k.as_str()))
        .map(|k| format!("{prefix}{k}"))
}

/// The message of type `M` on `topic` that `json` describes; a missing header is a zero one
/// (the publisher stamps it).
pub fn message_from_json<M: Message>(topic: &str, json: &str) -> Result<M, PutMessageError> {
    let not_object = |reason: String| PutMessageError::NotAnObject {
        topic: topic.to_string(),
        reason,
    };
    let v: Value = serde_json::from_str(json).map_err(|e| not_object(e.to_string()))?;
    let Value::Object(mut obj) = v else {
        return Err(not_object(format!("{json} is not an object")));
    };
    let type_name = M::TYPE_NAME.trim_start_matches("sailbench::");
    let names: Vec<&str> = M::FIELDS.iter().map(|f| f.name).collect();
    let unknown = |field: String, expected: String| PutMessageError::UnknownField {
        topic: topic.to_string(),
        field,
        type_name: type_name.to_string(),
        expected,
    };
    if let Some(k) = unknown_key(&obj, &names, "") {
        return Err(unknown(k, names.join(", ")));
    }
    if let Some(Value::Object(h)) = obj.get("header") {
        if let Some(k) = unknown_key(h, &HEADER_FIELDS, "header.") {
            return Err(unknown(
                k,
                format!("a header of {}", HEADER_FIELDS.join(", ")),
            ));
        }
    }
    for (field, value) in &obj {
        let (Some((range, whose)), Some(x)) = (field_range(M::TYPE_NAME, field), value.as_f64())
        else {
            continue;
        };
        if !range.contains(&x) {
            return Err(PutMessageError::OutOfRange {
                topic: topic.to_string(),
                field: field.clone(),
                value: value.to_string(),
                expected: format!("a number in [{}, {}], {whose}", range.start(), range.end()),
            });
        }
    }
    obj.entry("header")
        .or_insert_with(|| serde_json::json!({"time_ns": 0, "seq": 0, "source": 0}));
    serde_json::from_value(Value::Object(obj)).map_err(|e| PutMessageError::Shape {
        topic: topic.to_string(),
        type_name: type_name.to_string(),
        reason: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_bus_schema::CompassHeading;

    fn motor(json: &str) -> Result<MotorCommand, PutMessageError> {
        message_from_json::<MotorCommand>("motor/cmd", json)
    }

    #[test]
    fn a_good_command_reads_with_or_without_its_header() {
        let m = motor(r#"{"left_duty":0.5,"right_duty":0}"#).unwrap();
        assert_eq!((m.left_duty, m.right_duty), (0.5, 0.0));
        let m =
            motor(r#"{"header":{"time_ns":7,"seq":1,"source":2},"left_duty":1,"right_duty":0}"#)
                .unwrap();
        assert_eq!(m.header.time_ns, 7);
        // The ends of the range are in it.
        assert!(motor(r#"{"left_duty":0,"right_duty":1}"#).is_ok());
    }

    #[test]
    fn an_unknown_field_is_named_with_the_fields_there_are() {
        let e = motor(r#"{"left_duty":0.5,"rigth_duty":0.5}"#).unwrap_err();
        let text = e.to_string();
        for want in ["motor/cmd", "rigth_duty", "MotorCommand", "right_duty"] {
            assert!(text.contains(want), "no {want:?} in: {text}");
        }
        let e = motor(r#"{"header":{"time":1},"left_duty":0,"right_duty":0}"#).unwrap_err();
        assert!(e.to_string().contains("header.time"), "{e}");
    }

    #[test]
    fn a_duty_out_of_range_is_named_with_its_value_and_range() {
        for (json, field, value) in [
            (r#"{"left_duty":5,"right_duty":0}"#, "left_duty", "5"),
            (r#"{"left_duty":0,"right_duty":-3}"#, "right_duty", "-3"),
            (
                r#"{"left_duty":1e300,"right_duty":0}"#,
                "left_duty",
                "1e+300",
            ),
        ] {
            let text = motor(json).unwrap_err().to_string();
            for want in [field, value, "[0, 1]", "duty range"] {
                assert!(text.contains(want), "no {want:?} in: {text}");
            }
        }
        let e =
            message_from_json::<RudderCommand>("rudder/cmd", r#"{"left_deg":41,"right_deg":0}"#)
                .unwrap_err();
        assert!(e.to_string().contains("[-40, 40]"), "{e}");
        // Topics without a range take any number their type takes.
        assert!(
            message_from_json::<CompassHeading>("sensors/compass", r#"{"heading_deg":500}"#)
                .is_ok()
        );
    }

    #[test]
    fn other_mistakes_are_named_too() {
        assert!(matches!(
            motor("[1, 2]"),
            Err(PutMessageError::NotAnObject { .. })
        ));
        assert!(matches!(
            motor("{left_duty"),
            Err(PutMessageError::NotAnObject { .. })
        ));
        let e = motor(r#"{"left_duty":0.5}"#).unwrap_err().to_string();
        assert!(e.contains("right_duty"), "{e}");
        let e = motor(r#"{"left_duty":"half","right_duty":0}"#).unwrap_err();
        assert!(matches!(e, PutMessageError::Shape { .. }), "{e}");
    }
}
