//! Turns a `toml` deserialisation error into a [`ParamsError`] that names the
//! dotted key and the value as written, by locating the error's byte span in
//! the document's spanned parse tree (arrays of tables appear as `key[i]`).

use crate::ParamsError;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The dotted key and the raw value text at byte `offset`, if any.
fn key_at(text: &str, offset: usize) -> Option<(String, String)> {
    let doc = DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    find(doc.get_ref(), text, offset, &mut path)
}

fn find<'i>(
    table: &DeTable<'i>,
    text: &str,
    offset: usize,
    path: &mut Vec<String>,
) -> Option<(String, String)> {
    for (k, v) in table.iter() {
        path.push(k.get_ref().to_string());
        let found = if k.span().contains(&offset) {
            Some((path.join("."), raw(text, v)))
        } else {
            find_value(v, text, offset, path)
        };
        path.pop();
        if found.is_some() {
            return found;
        }
    }
    None
}

/// Looks inside `v` (tables and arrays, arrays as `key[i]`), falling back to
/// `v` itself when the offset lies in its span.
fn find_value<'i>(
    v: &Spanned<DeValue<'i>>,
    text: &str,
    offset: usize,
    path: &mut Vec<String>,
) -> Option<(String, String)> {
    let inner = match v.get_ref() {
        DeValue::Table(inner) => find(inner, text, offset, path),
        DeValue::Array(items) => items.iter().enumerate().find_map(|(i, item)| {
            let last = path.pop().unwrap_or_default();
            path.push(format!("{last}[{i}]"));
            let found = find_value(item, text, offset, path);
            path.pop();
            path.push(last);
            found
        }),
        _ => None,
    };
    inner.or_else(|| {
        v.span()
            .contains(&offset)
            .then(|| (path.join("."), raw(text, v)))
    })
}

/// The dotted key and raw value of `field` in the table `table`; when `table` is an item of
/// an array of tables (`faults[0]`: the error's span may point at the array's first header
/// whichever item it is about), in the first item of that array that has `field`.
fn field_in(text: &str, table: &str, field: &str) -> Option<(String, String)> {
    let Some((array, _)) = table.rsplit_once('[').filter(|_| table.ends_with(']')) else {
        let key = format!("{table}.{field}");
        return value_of(text, &key).map(|v| (key, v));
    };
    (0..)
        .map_while(|i| {
            let item = format!("{array}[{i}]");
            value_of(text, &item).map(|_| item)
        })
        .find_map(|item| {
            let key = format!("{item}.{field}");
            value_of(text, &key).map(|v| (key, v))
        })
}

/// The raw text of the value at the dotted `key` (array items as `key[i]`).
fn value_of(text: &str, key: &str) -> Option<String> {
    let doc = DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let mut parts = key.split('.').peekable();
    while let Some(part) = parts.next() {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, Some(i.strip_suffix(']')?.parse::<usize>().ok()?)),
            None => (part, None),
        };
        let mut v = table.get(name)?;
        if let Some(i) = index {
            match v.get_ref() {
                DeValue::Array(items) => v = items.get(i)?,
                _ => return None,
            }
        }
        if parts.peek().is_none() {
            return Some(raw(text, v));
        }
        match v.get_ref() {
            DeValue::Table(inner) => table = inner,
            _ => return None,
        }
    }
    None
}

fn raw(text: &str, v: &Spanned<DeValue<'_>>) -> String {
    match v.get_ref() {
        DeValue::Table(_) => "<table>".to_owned(),
        DeValue::Array(_)
            if text
                .get(v.span())
                .is_none_or(|t| !t.trim_start().starts_with('[')) =>
        {
            "<array of tables>".to_owned()
        }
        _ => text.get(v.span()).unwrap_or("?").trim().to_owned(),
    }
}

/// 1-based line and column of byte `offset`.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Text between the first pair of backticks in `s`.
fn backticked(s: &str) -> Option<&str> {
    let start = s.find('`')? + 1;
    let len = s[start..].find('`')?;
    Some(&s[start..start + len])
}

/// Builds the error for a failed `toml::from_str` of `text` (named `file`).
pub fn deserialize_error(text: &str, file: &str, e: &toml::de::Error) -> ParamsError {
    let file = file.to_owned();
    let message = e.message().to_owned();
    // A syntax error: the document itself does not parse.
    if let Err(se) = DeTable::parse(text) {
        let (line, column) = se.span().map_or((0, 0), |s| line_col(text, s.start));
        return ParamsError::Syntax {
            file,
            line,
            column,
            message: se.message().to_owned(),
        };
    }
    let located = e.span().and_then(|s| key_at(text, s.start));
    let expected = message
        .split_once("expected ")
        .map_or_else(|| message.clone(), |(_, rest)| rest.to_owned());
    if message.starts_with("unknown field") {
        let field = backticked(&message).unwrap_or("?");
        let (key, value) = match located {
            // A tagged enum (`kind = ...` tables) reports the whole table: name the field
            // inside it.
            Some((table, v)) if v == "<table>" => field_in(text, &table, field)
                .unwrap_or_else(|| (format!("{table}.{field}"), "?".to_owned())),
            Some(found) => found,
            None => (field.to_owned(), "?".to_owned()),
        };
        return ParamsError::UnknownKey {
            file,
            key,
            value,
            expected,
        };
    }
    if message.starts_with("missing field") {
        let field = backticked(&message).unwrap_or("?");
        let key = match located {
            Some((table, _)) => format!("{table}.{field}"),
            None => field.to_owned(),
        };
        return ParamsError::MissingKey {
            file,
            key,
            expected: "a value (every key is required)".to_owned(),
        };
    }
    if message.starts_with("invalid type") || message.starts_with("invalid value") {
        let (key, value) = located.unwrap_or_else(|| ("?".to_owned(), "?".to_owned()));
        return ParamsError::WrongType {
            file,
            key,
            value,
            expected,
        };
    }
    if message.starts_with("unknown variant") {
        if let Some((key, value)) = located {
            return ParamsError::Invalid {
                file,
                key,
                value,
                expected: format!("one of {expected}"),
            };
        }
    }
    ParamsError::Other { file, message }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_nested_keys() {
        let text = "[a]\nx = 1\n[a.b]\ny = \"s\"\n";
        let off = text.find("\"s\"").unwrap();
        assert_eq!(key_at(text, off), Some(("a.b.y".into(), "\"s\"".into())));
        let off = text.find('x').unwrap();
        assert_eq!(key_at(text, off), Some(("a.x".into(), "1".into())));
    }

    #[test]
    fn finds_keys_in_arrays_of_tables() {
        let text = "[[c]]\nx = 1\n[[c]]\nx = 2\ny = true\n";
        let off = text.find("true").unwrap();
        assert_eq!(key_at(text, off), Some(("c[1].y".into(), "true".into())));
    }

    #[test]
    fn an_unknown_field_of_a_tagged_table_is_named_inside_it() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
        #[allow(dead_code)]
        enum F {
            Gust { start_s: f64 },
        }
        #[derive(Debug, serde::Deserialize)]
        #[allow(dead_code)]
        struct D {
            faults: Vec<F>,
        }
        let text = "[[faults]]\nkind = \"gust\"\nstart_s = 1.0\n[[faults]]\nkind = \"gust\"\nstart_s = 2.0\nspeed_delta = 0.4\n";
        let e = toml::from_str::<D>(text).expect_err("unknown key");
        match deserialize_error(text, "f.toml", &e) {
            ParamsError::UnknownKey { key, value, .. } => {
                assert_eq!(
                    (key.as_str(), value.as_str()),
                    ("faults[1].speed_delta", "0.4")
                );
            }
            other => panic!("{other}"),
        }
    }

    #[test]
    fn an_unknown_enum_variant_names_its_key_value_and_the_variants() {
        #[derive(Debug, serde::Deserialize)]
        #[serde(rename_all = "snake_case")]
        enum Kind {
            Bno055,
        }
        #[derive(Debug, serde::Deserialize)]
        struct Compass {
            #[allow(dead_code)]
            kind: Kind,
        }
        #[derive(Debug, serde::Deserialize)]
        struct File {
            #[allow(dead_code)]
            compass: Compass,
        }
        let text = "[compass]\nkind = \"hmc5883l\"\n";
        let e = toml::from_str::<File>(text).expect_err("unknown variant");
        let e = deserialize_error(text, "r.toml", &e);
        assert!(matches!(e, ParamsError::Invalid { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "r.toml: key `compass.kind` = \"hmc5883l\"; expected one of `bno055`"
        );
    }

    #[test]
    fn line_col_is_one_based() {
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
