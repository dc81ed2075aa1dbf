//! Test support for the crates' tests of their parameter files: the scaffolding every
//! `tests/params_files.rs` needs (the shipped files on disk match the compiled-in copies,
//! every key is commented, one line of a file replaced, an error mentions what it must).
//!
//! Not part of the API: every function here panics when its check fails, as a test does.

use std::fmt::Debug;
use std::path::{Path, PathBuf};

use crate::{ParamsError, ShippedFile};

/// The `*.toml` files of `dir`, sorted by name.
///
/// # Panics
/// If `dir` cannot be listed.
pub fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let list = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let mut files: Vec<PathBuf> = list
        .map(|entry| {
            entry
                .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
                .path()
        })
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

/// How the test of one shipped file checks its copy on disk: the file name and the check.
pub type ShippedCheck = (&'static str, fn(&Path));

/// The check of `T`'s file on disk: it loads, and equals the compiled-in copy.
pub fn shipped<T: ShippedFile + PartialEq + Debug>() -> ShippedCheck {
    let name = T::NAME.rsplit('/').next().unwrap_or(T::NAME);
    (name, |path| {
        let on_disk = T::load(path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            on_disk,
            T::shipped(),
            "{}: the compiled-in copy differs from the file",
            path.display()
        );
    })
}

/// Every `*.toml` file of `dir` is one of `files` and passes its check, and every one of
/// `files` is there.
///
/// # Panics
/// On a file no check names ("add it to this test"), a failed check, or a missing file.
pub fn assert_dir_holds_shipped(dir: &Path, files: &[ShippedCheck]) {
    let mut seen = 0;
    for path in toml_files(dir) {
        let name = path.file_name().and_then(|n| n.to_str());
        match files.iter().find(|(n, _)| Some(*n) == name) {
            Some((_, check)) => check(&path),
            None => panic!("unexpected parameter file {name:?}: add it to this test"),
        }
        seen += 1;
    }
    assert_eq!(
        seen,
        files.len(),
        "{}: shipped files missing",
        dir.display()
    );
}

/// Every key line of `text` (the file `name`) carries a trailing `#` comment: its unit and
/// source. Blank lines, comment lines and `[table]` headers are exempt; `[[array]]` entry
/// headers are not.
///
/// # Panics
/// On the first key without a comment.
pub fn assert_keys_commented(name: &str, text: &str) {
    for line in text.lines() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') || (t.starts_with('[') && !t.starts_with("[[")) {
            continue;
        }
        assert!(t.contains('#'), "{name}: key without a comment: {t}");
    }
}

/// `text` with the first line setting `key` replaced by `new_line`: inside the table whose
/// header starts with `section` (`"[battery]"`, say), or anywhere if `section` is empty.
///
/// # Panics
/// If no such line is found.
pub fn replace_key(text: &str, section: &str, key: &str, new_line: &str) -> String {
    let mut in_section = section.is_empty();
    let mut done = false;
    let prefix = format!("{key} ");
    let out: Vec<&str> = text
        .lines()
        .map(|l| {
            let t = l.trim_start();
            if t.starts_with('[') {
                in_section = t.starts_with(section);
            }
            if !done && in_section && t.starts_with(&prefix) {
                done = true;
                new_line
            } else {
                l
            }
        })
        .collect();
    assert!(done, "key {key} not found");
    out.join("\n")
}

/// The error `T` gives for `text`, named as its shipped file.
///
/// # Panics
/// If `text` loads.
pub fn rejection<T: ShippedFile + Debug>(text: &str) -> ParamsError {
    match T::from_toml_str(text, T::NAME) {
        Ok(p) => panic!("{}: accepted {p:?}", T::NAME),
        Err(e) => e,
    }
}

/// `msg` mentions each of `parts`.
///
/// # Panics
/// On the first part it lacks.
pub fn assert_mentions(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message {msg:?} does not mention {p:?}");
    }
}

/// Loading `T` from a file that does not exist is a read error naming the path.
///
/// # Panics
/// If it is anything else.
pub fn assert_missing_file_named<T: ShippedFile + Debug>() {
    let path = format!(
        "/nonexistent/{}",
        T::NAME.rsplit('/').next().unwrap_or(T::NAME)
    );
    let e = T::load(Path::new(&path)).unwrap_err();
    assert!(matches!(e, ParamsError::Read { .. }), "{e:?}");
    assert_mentions(&e.to_string(), &[&path]);
}

/// Stamps out the tests of a crate's shipped parameter files, for the files of the types
/// given (each a [`ShippedFile`]) in the crate's `params` folder:
/// `every_shipped_params_file_parses` ([`assert_dir_holds_shipped`]),
/// `every_shipped_key_has_a_comment` ([`assert_keys_commented`]) and
/// `a_missing_file_names_the_path` ([`assert_missing_file_named`]).
#[macro_export]
#[doc(hidden)]
macro_rules! shipped_params_tests {
    ($($file:ty),+ $(,)?) => {
        #[test]
        fn every_shipped_params_file_parses() {
            $crate::testing::assert_dir_holds_shipped(
                &::std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("params"),
                &[$($crate::testing::shipped::<$file>()),+],
            );
        }

        #[test]
        fn every_shipped_key_has_a_comment() {
            $(
                $crate::testing::assert_keys_commented(
                    <$file as $crate::ShippedFile>::NAME,
                    <$file as $crate::ShippedFile>::TEXT,
                );
            )+
        }

        #[test]
        fn a_missing_file_names_the_path() {
            $($crate::testing::assert_missing_file_named::<$file>();)+
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "[a]\nk = 1 # one\n[b]\nk = 2 # two\n";

    #[test]
    fn a_key_is_replaced_in_its_section_only_once() {
        assert_eq!(
            replace_key(TEXT, "[b]", "k", "k = 3"),
            "[a]\nk = 1 # one\n[b]\nk = 3"
        );
        assert_eq!(
            replace_key(TEXT, "", "k", "k = 0"),
            "[a]\nk = 0\n[b]\nk = 2 # two"
        );
    }

    #[test]
    #[should_panic(expected = "key j not found")]
    fn a_missing_key_is_a_failure() {
        replace_key(TEXT, "", "j", "j = 1");
    }

    #[test]
    fn keys_need_a_comment_and_array_headers_too() {
        assert_keys_commented("t.toml", TEXT);
        let bare = std::panic::catch_unwind(|| assert_keys_commented("t.toml", "[[cams]]\n"));
        assert!(bare.is_err());
    }
}
