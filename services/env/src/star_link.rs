//! The link to the real STAr PC: its position datagrams, parsed into camera fixes.
//!
//! The STAr PC sends one UDP datagram per fix, UTF-8 text, comma separated:
//!
//! ```text
//! x_m,y_m[,quality[,frame_id[,camera]]]
//! 3.125,7.500,0.9,1042,3
//! ```
//!
//! `x_m`, `y_m` are pool coordinates in metres (the bench's frame, see docs), `quality` in
//! [0, 1] (default 1), `frame_id` the camera frame counter (default: counted by the link),
//! `camera` 0-5 (default 255, unknown). `sailbench star-link` publishes each datagram as
//! `star/fix`. A STAr PC that speaks zenoh can instead put the `CameraFix` envelope of
//! docs/wire-format.md on `sailbench/<rig>/star/fix` directly.

/// One parsed datagram.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StarDatagram {
    /// x, m.
    pub x_m: f64,
    /// y, m.
    pub y_m: f64,
    /// Quality, 0-1.
    pub quality: f64,
    /// Frame counter, if the STAr PC sent one.
    pub frame_id: Option<u32>,
    /// Camera, 0-5, or 255.
    pub camera: u8,
}

/// Why a datagram was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StarParseError {
    /// Not UTF-8 text.
    #[error("datagram is not UTF-8 text")]
    NotText,
    /// Fewer than two or more than five fields.
    #[error("datagram has {0} fields; expected x_m,y_m[,quality[,frame_id[,camera]]]")]
    Fields(usize),
    /// A field does not parse or is out of range.
    #[error("field '{field}' = {value:?}: expected {expected}")]
    Field {
        /// Field name.
        field: &'static str,
        /// Text received.
        value: String,
        /// What would be accepted.
        expected: &'static str,
    },
}

fn num(
    field: &'static str,
    text: &str,
    lo: f64,
    hi: f64,
    expected: &'static str,
) -> Result<f64, StarParseError> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && (lo..=hi).contains(&v) => Ok(v),
        _ => Err(StarParseError::Field {
            field,
            value: text.trim().to_string(),
            expected,
        }),
    }
}

/// Parses one datagram.
pub fn parse_star_datagram(bytes: &[u8]) -> Result<StarDatagram, StarParseError> {
    let text = std::str::from_utf8(bytes).map_err(|_| StarParseError::NotText)?;
    let fields: Vec<&str> = text.trim().split(',').collect();
    if !(2..=5).contains(&fields.len()) {
        return Err(StarParseError::Fields(fields.len()));
    }
    let x_m = num(
        "x_m",
        fields[0],
        -100.0,
        100.0,
        "a finite number of metres in [-100, 100]",
    )?;
    let y_m = num(
        "y_m",
        fields[1],
        -100.0,
        100.0,
        "a finite number of metres in [-100, 100]",
    )?;
    let quality = match fields.get(2) {
        Some(q) => num("quality", q, 0.0, 1.0, "a number in [0, 1]")?,
        None => 1.0,
    };
    let frame_id = match fields.get(3) {
        Some(f) => Some(f.trim().parse::<u32>().map_err(|_| StarParseError::Field {
            field: "frame_id",
            value: f.trim().to_string(),
            expected: "an unsigned 32-bit integer",
        })?),
        None => None,
    };
    let camera = match fields.get(4) {
        Some(c) => match c.trim().parse::<u8>() {
            Ok(v) if v <= 5 || v == 255 => v,
            _ => {
                return Err(StarParseError::Field {
                    field: "camera",
                    value: c.trim().to_string(),
                    expected: "0 to 5, or 255 for unknown",
                })
            }
        },
        None => 255,
    };
    Ok(StarDatagram {
        x_m,
        y_m,
        quality,
        frame_id,
        camera,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_and_short_forms_parse() {
        let d = parse_star_datagram(b"3.125,7.5,0.9,1042,3\n").unwrap();
        assert_eq!(
            (d.x_m, d.y_m, d.quality, d.frame_id, d.camera),
            (3.125, 7.5, 0.9, Some(1042), 3)
        );
        let d = parse_star_datagram(b" 1, 2 ").unwrap();
        assert_eq!((d.quality, d.frame_id, d.camera), (1.0, None, 255));
    }

    #[test]
    fn bad_datagrams_name_field_and_value() {
        let e = parse_star_datagram(b"1,nan").unwrap_err();
        assert!(
            e.to_string().contains("y_m") && e.to_string().contains("nan"),
            "{e}"
        );
        let e = parse_star_datagram(b"1,2,1.5").unwrap_err();
        assert!(
            e.to_string().contains("quality") && e.to_string().contains("1.5"),
            "{e}"
        );
        let e = parse_star_datagram(b"1,2,1,x").unwrap_err();
        assert!(e.to_string().contains("frame_id"), "{e}");
        let e = parse_star_datagram(b"1,2,1,3,9").unwrap_err();
        assert!(
            e.to_string().contains("camera") && e.to_string().contains('9'),
            "{e}"
        );
        assert_eq!(
            parse_star_datagram(b"1").unwrap_err(),
            StarParseError::Fields(1)
        );
        assert_eq!(
            parse_star_datagram(&[0xff, 0xfe]).unwrap_err(),
            StarParseError::NotText
        );
    }
}
