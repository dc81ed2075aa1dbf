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
        let (key, value) = located.unwrap_or_else(|| {
            let k = backticked(&message).unwrap_or("?").to_owned();
            (k, "?".to_owned())
        });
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
    fn line_col_is_one_based() {
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
