//! The one way a parameter file is read: [`ParamsFile`] (parse with the schema's
//! `deny_unknown_fields`, then the type's range checks, reading bounded by [`read`]) and
//! [`ShippedFile`], the copy the program carries. Every parameter file of the workspace
//! implements them, so a new file is one `validate` and two constants.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::check::{parse, read};
use crate::ParamsError;

/// A TOML parameter file: its schema, then its range checks.
pub trait ParamsFile: DeserializeOwned {
    /// Range checks; `file` names the source in every error.
    fn validate(&self, file: &str) -> Result<(), ParamsError>;

    /// Parses and validates a text; `file` names it in errors.
    fn from_toml_str(text: &str, file: &str) -> Result<Self, ParamsError> {
        let p: Self = parse(text, file)?;
        p.validate(file)?;
        Ok(p)
    }

    /// Reads (bounded, regular files only), parses and validates a file.
    fn load(path: &Path) -> Result<Self, ParamsError> {
        Self::from_toml_str(&read(path)?, &path.display().to_string())
    }
}

/// A parameter file the program carries, compiled in.
pub trait ShippedFile: ParamsFile {
    /// The shipped file's text.
    const TEXT: &'static str;
    /// Its name in errors, as the repository holds it (`params/star.toml`).
    const NAME: &'static str;

    /// The shipped file, parsed and validated.
    ///
    /// # Panics
    /// Only if the compiled-in file is invalid, which each crate's test of its shipped files
    /// rules out.
    fn shipped() -> Self {
        match Self::from_toml_str(Self::TEXT, Self::NAME) {
            Ok(p) => p,
            Err(e) => panic!("the shipped {} is invalid: {e}", Self::NAME),
        }
    }
}

/// Implements [`ShippedFile`] for a [`ParamsFile`] type from its text and name, and
/// `Default` as that shipped file:
/// `sailbench_params::shipped_file!(StarParams, STAR_TOML, "params/star.toml");`.
#[macro_export]
macro_rules! shipped_file {
    ($t:ty, $text:expr, $name:expr) => {
        impl $crate::ShippedFile for $t {
            const TEXT: &'static str = $text;
            const NAME: &'static str = $name;
        }

        impl Default for $t {
            /// The shipped file ([`ShippedFile::shipped`](sailbench_params::ShippedFile::shipped)).
            fn default() -> Self {
                <$t as $crate::ShippedFile>::shipped()
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Check;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Gain {
        k: f64,
    }

    impl ParamsFile for Gain {
        fn validate(&self, file: &str) -> Result<(), ParamsError> {
            Check { file }.closed("k", self.k, 0.0, 1.0)
        }
    }

    crate::shipped_file!(Gain, "k = 0.5\n", "params/gain.toml");

    #[test]
    fn a_file_is_parsed_then_range_checked_naming_file_key_and_value() {
        assert_eq!(Gain::shipped().k, 0.5);
        assert_eq!(Gain::default().k, 0.5, "the default is the shipped file");
        let e = Gain::from_toml_str("k = 2.0\n", "g.toml")
            .unwrap_err()
            .to_string();
        for want in ["g.toml", "k", "2"] {
            assert!(e.contains(want), "no {want:?} in: {e}");
        }
        let e = Gain::from_toml_str("k = 0.5\nj = 1\n", "g.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("g.toml") && e.contains('j'), "{e}");
    }

    #[test]
    fn load_names_a_missing_file() {
        let e = Gain::load(Path::new("/nonexistent/gain.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/gain.toml"), "{e}");
    }
}
