//! Shared loading and range-check helpers for the parameter files.

use crate::{deserialize_error, ParamsError};
use serde::de::DeserializeOwned;
use std::path::Path;

/// The most a parameter, scenario, rig or map file may hold, bytes. The largest shipped file
/// (the forward-force map) is 0.6 MB; the cap keeps `/dev/zero` or a runaway file from
/// filling memory.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// Reads a regular file of at most [`MAX_FILE_BYTES`] into a string (see [`read_bytes_up_to`]).
pub fn read_text(path: &Path) -> std::io::Result<String> {
    read_text_up_to(path, MAX_FILE_BYTES)
}

/// Reads a regular file of at most `max` bytes into a string: [`read_bytes_up_to`], then
/// UTF-8 text.
pub fn read_text_up_to(path: &Path, max: u64) -> std::io::Result<String> {
    String::from_utf8(read_bytes_up_to(path, max)?).map_err(|e| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (byte {} is not); expected a text file",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Reads a regular file of at most [`MAX_FILE_BYTES`] (see [`read_bytes_up_to`]).
pub fn read_bytes(path: &Path) -> std::io::Result<Vec<u8>> {
    read_bytes_up_to(path, MAX_FILE_BYTES)
}

/// Reads a regular file of at most `max` bytes: the one reader of every file the tools open
/// (parameter, scenario, rig, run and campaign files, records, certificates and keys). A
/// FIFO, a device, a directory or a socket is refused before it is opened (reading one
/// could block forever or never end); the file is then opened without blocking and checked
/// again on the open handle (what was opened may have been swapped in meanwhile). A file
/// over the cap is refused by its size and, should it grow meanwhile, by what was read. The
/// error says what was found and what was expected; the caller names the path
/// ([`read`] does).
pub fn read_bytes_up_to(path: &Path, max: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    use std::os::unix::fs::OpenOptionsExt;
    let meta = std::fs::metadata(path)?;
    regular(&meta, max)?;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)?;
    let meta = file.metadata()?;
    regular(&meta, max)?;
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(max.saturating_add(1)).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(too_big(bytes.len() as u64, max));
    }
    Ok(bytes)
}

fn too_big(n: u64, max: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidData,
        format!("{n} bytes or more; expected at most {max} bytes (a regular file)"),
    )
}

/// A regular file of at most `max` bytes, or what it is instead.
fn regular(meta: &std::fs::Metadata, max: u64) -> std::io::Result<()> {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if !t.is_file() {
        let what = if t.is_dir() {
            "a directory"
        } else if t.is_fifo() {
            "a FIFO"
        } else if t.is_char_device() || t.is_block_device() {
            "a device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a regular file"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what}; expected a regular file of at most {max} bytes"),
        ));
    }
    if meta.len() > max {
        return Err(too_big(meta.len(), max));
    }
    Ok(())
}

/// The lines of a line-based text file (a CSV map, say) that carry content, each trimmed
/// and with its 1-based line number: empty lines and lines that start with `#` are skipped.
pub fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(idx, raw)| (idx + 1, raw.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// Reads a file with [`read_text`], naming it in the error.
pub fn read(path: &Path) -> Result<String, ParamsError> {
    read_text(path).map_err(|source| ParamsError::Read {
        file: path.display().to_string(),
        source,
    })
}

/// Deserialises `text` (named `file` in errors) with the schema's
/// `deny_unknown_fields`; no range checks yet.
pub fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, ParamsError> {
    toml::from_str(text).map_err(|e| deserialize_error(text, file, &e))
}

/// Range checks that name the file in every error.
#[derive(Debug, Clone, Copy)]
pub struct Check<'a> {
    /// File path or name.
    pub file: &'a str,
}

impl Check<'_> {
    /// A finite value, or `NotFinite` naming the key.
    pub fn finite(&self, key: &str, v: f64, expected: &str) -> Result<(), ParamsError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(ParamsError::NotFinite {
                file: self.file.to_owned(),
                key: key.to_owned(),
                value: v,
                expected: expected.to_owned(),
            })
        }
    }

    /// An out-of-range error for `key`.
    pub fn out(&self, key: &str, v: f64, expected: String) -> ParamsError {
        ParamsError::OutOfRange {
            file: self.file.to_owned(),
            key: key.to_owned(),
            value: v,
            expected,
        }
    }

    /// A finite `v` for which `inside` holds, or an error saying `expected`.
    fn within(
        &self,
        key: &str,
        v: f64,
        expected: String,
        inside: impl FnOnce(f64) -> bool,
    ) -> Result<(), ParamsError> {
        self.finite(key, v, &expected)?;
        if inside(v) {
            Ok(())
        } else {
            Err(self.out(key, v, expected))
        }
    }

    /// `lo <= v <= hi`.
    pub fn closed(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        let expected = format!("a number in [{lo}, {hi}]");
        self.within(key, v, expected, |v| (lo..=hi).contains(&v))
    }

    /// `lo < v <= hi`.
    pub fn open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        let expected = format!("a number in ({lo}, {hi}]");
        self.within(key, v, expected, |v| v > lo && v <= hi)
    }

    /// `lo <= v < hi` (a probability that must leave some frames, say).
    pub fn half_open(&self, key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ParamsError> {
        let expected = format!("a number in [{lo}, {hi})");
        self.within(key, v, expected, |v| v >= lo && v < hi)
    }

    /// An integer in `[lo, hi]`.
    pub fn int(&self, key: &str, v: u32, lo: u32, hi: u32) -> Result<(), ParamsError> {
        if (lo..=hi).contains(&v) {
            Ok(())
        } else {
            Err(self.out(key, f64::from(v), format!("an integer in [{lo}, {hi}]")))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn devices_fifos_and_directories_are_refused_without_blocking() {
        let dir = std::env::temp_dir().join(format!("params-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fifo = dir.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.unwrap().success(), "mkfifo");
        for (path, what) in [
            (Path::new("/dev/zero"), "a device"),
            (fifo.as_path(), "a FIFO"),
            (dir.as_path(), "a directory"),
        ] {
            let e = read(path).expect_err("refused").to_string();
            assert!(
                e.contains(&path.display().to_string()) && e.contains(what),
                "{e}"
            );
        }
        let big = dir.join("big.toml");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(MAX_FILE_BYTES + 1).unwrap();
        let e = read(&big).expect_err("too big").to_string();
        assert!(e.contains("expected at most"), "{e}");
        std::fs::write(&big, "a = 1\n").unwrap();
        assert_eq!(read(&big).unwrap(), "a = 1\n");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_bytes_reader_holds_to_its_cap_and_says_what_it_expected() {
        let dir = std::env::temp_dir().join(format!("params-bytes-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("key.pem");
        std::fs::write(&f, [0xff, 0xfe, b'a']).unwrap();
        assert_eq!(read_bytes_up_to(&f, 3).unwrap(), vec![0xff, 0xfe, b'a']);
        let e = read_bytes_up_to(&f, 2).unwrap_err().to_string();
        assert!(
            e.contains("3 bytes or more; expected at most 2 bytes"),
            "{e}"
        );
        let e = read_text(&f).unwrap_err().to_string();
        assert!(e.contains("not UTF-8 text (byte 0"), "{e}");
        let fifo = dir.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        assert!(made.unwrap().success(), "mkfifo");
        let e = read_bytes_up_to(&fifo, 100).unwrap_err().to_string();
        assert_eq!(e, "a FIFO; expected a regular file of at most 100 bytes");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
