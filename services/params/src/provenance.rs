//! Where every value of a parameter file comes from: unit, source and plausible range,
//! written as a trailing comment on the value's own line,
//!
//! ```toml
//! mass_kg = 0.601   # kg | paper: Section II, "weights 601g" | [0.55, 0.65] | boat mass
//! ```
//!
//! i.e. `# <unit> | <kind>: <detail> | [<lo>, <hi>] | <note>` (the note is optional). A
//! comment is what every typed loader ignores, so the files load exactly as before; this
//! module reads the comments back (through the `toml` crate's spanned parse tree, so a `#`
//! inside a string is never taken for one), checks that every value has one and lies in its
//! plausible range, and renders them as `docs/parameters.md`.
//!
//! The plausible range is what a physical estimate, a datasheet or the paper admits for the
//! value; it is tighter than the validity range the loader enforces (a key the loader takes in
//! [0, 100] may be plausible only in [0.05, 0.5]). A fitted value outside it means the fit
//! pushed a discrepancy into the wrong parameter.

use crate::ParamsError;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// Where a value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum SourceKind {
    /// Stated in the paper (the detail says where).
    Paper,
    /// From a component's datasheet.
    Datasheet,
    /// A physical estimate (the detail gives the estimate or its basis).
    Estimate,
    /// Fitted by a command on named data (the detail names both).
    Fitted,
    /// A setting of the bench or the emulation with no physical counterpart (a step size,
    /// a grid spacing, a layout choice).
    Setting,
    /// Set by hand for the behaviour it produces (the detail says against what, and what a
    /// physical estimate would give). The only kind allowed outside its plausible range, and
    /// then listed as such in `docs/parameters.md`.
    Tuned,
}

impl SourceKind {
    const ALL: [(Self, &'static str); 6] = [
        (Self::Paper, "paper"),
        (Self::Datasheet, "datasheet"),
        (Self::Estimate, "estimate"),
        (Self::Fitted, "fitted"),
        (Self::Setting, "setting"),
        (Self::Tuned, "tuned"),
    ];

    /// The word written in the file.
    pub fn word(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(k, _)| *k == self)
            .map_or("?", |(_, w)| w)
    }

    fn parse(word: &str) -> Option<Self> {
        Self::ALL.iter().find(|(_, w)| *w == word).map(|(k, _)| *k)
    }
}

/// The annotation of one value.
#[derive(Debug, Clone, PartialEq)]
pub struct Annotation {
    /// Unit (`-` for a pure number).
    pub unit: String,
    /// Kind of source.
    pub kind: SourceKind,
    /// Where exactly (paper section, datasheet, the estimate, the command and its data).
    pub detail: String,
    /// Plausible range, inclusive.
    pub lo: f64,
    /// Plausible range, inclusive.
    pub hi: f64,
    /// Free text (what the value is).
    pub note: String,
}

/// What an annotation looks like, for error messages.
pub const FORMAT: &str =
    "a trailing comment `# <unit> | <paper|datasheet|estimate|fitted|setting|tuned>: <detail> | [lo, hi] | <note>`";

impl Annotation {
    /// Parses the text of a comment (with or without its leading `#`).
    pub fn parse(comment: &str) -> Result<Self, String> {
        let body = comment.trim().trim_start_matches('#').trim();
        let mut parts = body.splitn(4, '|').map(str::trim);
        let unit = parts.next().filter(|u| !u.is_empty()).ok_or("no unit")?;
        let source = parts.next().ok_or("no source")?;
        let (kind, detail) = source
            .split_once(':')
            .ok_or_else(|| format!("source `{source}` has no `<kind>: <detail>`"))?;
        let kind = SourceKind::parse(kind.trim()).ok_or_else(|| {
            format!(
                "source kind `{}` is none of paper, datasheet, estimate, fitted, setting, tuned",
                kind.trim()
            )
        })?;
        let detail = detail.trim();
        if detail.is_empty() {
            return Err("the source names nothing after its kind".into());
        }
        let range = parts.next().ok_or("no plausible range")?;
        let (lo, hi) = range
            .strip_prefix('[')
            .and_then(|r| r.strip_suffix(']'))
            .and_then(|r| r.split_once(','))
            .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)))
            .filter(|(a, b)| a.is_finite() && b.is_finite() && a <= b)
            .ok_or_else(|| format!("plausible range `{range}` is not `[lo, hi]` with lo <= hi"))?;
        Ok(Self {
            unit: unit.to_owned(),
            kind,
            detail: detail.to_owned(),
            lo,
            hi,
            note: parts.next().unwrap_or("").to_owned(),
        })
    }

    /// The comment text, `# ...`, that [`Annotation::parse`] reads back.
    pub fn render(&self) -> String {
        let mut s = format!(
            "# {} | {}: {} | [{}, {}]",
            self.unit,
            self.kind.word(),
            self.detail,
            self.lo,
            self.hi
        );
        if !self.note.is_empty() {
            s.push_str(" | ");
            s.push_str(&self.note);
        }
        s
    }
}

/// One value of a file with its annotation.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Dotted key (array-of-tables items as `key[i]`).
    pub key: String,
    /// The value as written.
    pub value: String,
    /// The value as a number, when it is one.
    pub number: Option<f64>,
    /// Its annotation.
    pub annotation: Annotation,
}

impl Entry {
    /// True when the value is a number inside its plausible range (a non-number has none).
    pub fn plausible(&self) -> bool {
        self.number
            .is_none_or(|v| v >= self.annotation.lo && v <= self.annotation.hi)
    }
}

/// Every leaf value of `text` (file `file`) with its annotation, in file order. A value
/// without one, or with one that does not parse, is an error naming the key.
pub fn entries(text: &str, file: &str) -> Result<Vec<Entry>, ParamsError> {
    let doc = DeTable::parse(text).map_err(|e| ParamsError::Other {
        file: file.to_owned(),
        message: e.message().to_owned(),
    })?;
    let mut leaves = Vec::new();
    collect(doc.get_ref(), &mut Vec::new(), &mut leaves);
    leaves.sort_by_key(|(_, v)| v.span().start);
    leaves
        .into_iter()
        .map(|(key, v)| {
            let span = v.span();
            let raw = text.get(span.clone()).unwrap_or("?").trim().to_owned();
            let rest = text.get(span.end..).unwrap_or("");
            let line = rest.split('\n').next().unwrap_or("").trim();
            let bad = |why: String| ParamsError::Invalid {
                file: file.to_owned(),
                key: key.clone(),
                value: raw.clone(),
                expected: format!("{FORMAT} on the value's line ({why})"),
            };
            if !line.starts_with('#') {
                return Err(bad("there is none".into()));
            }
            let annotation = Annotation::parse(line).map_err(bad)?;
            let number = match v.get_ref() {
                #[allow(clippy::cast_precision_loss)] // a parameter integer is far below 2^52
                DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                    .ok()
                    .map(|i| i as f64),
                DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
                _ => None,
            };
            Ok(Entry {
                key,
                value: raw,
                number,
                annotation,
            })
        })
        .collect()
}

fn collect<'a, 'i>(
    table: &'a DeTable<'i>,
    path: &mut Vec<String>,
    out: &mut Vec<(String, &'a Spanned<DeValue<'i>>)>,
) {
    for (k, v) in table.iter() {
        path.push(k.get_ref().to_string());
        match v.get_ref() {
            DeValue::Table(inner) => collect(inner, path, out),
            DeValue::Array(items)
                if items
                    .iter()
                    .all(|i| matches!(i.get_ref(), DeValue::Table(_)))
                    && !items.is_empty() =>
            {
                let name = path.pop().unwrap_or_default();
                for (i, item) in items.iter().enumerate() {
                    path.push(format!("{name}[{i}]"));
                    if let DeValue::Table(inner) = item.get_ref() {
                        collect(inner, path, out);
                    }
                    path.pop();
                }
                path.push(name);
            }
            _ => out.push((path.join("."), v)),
        }
        path.pop();
    }
}

/// Checks that every value of `text` is annotated and lies in its plausible range (a `tuned`
/// value may lie outside: it says so); the first that does not is the error.
pub fn check(text: &str, file: &str) -> Result<Vec<Entry>, ParamsError> {
    let all = entries(text, file)?;
    if let Some(e) = all
        .iter()
        .find(|e| !e.plausible() && e.annotation.kind != SourceKind::Tuned)
    {
        return Err(ParamsError::OutOfRange {
            file: file.to_owned(),
            key: e.key.clone(),
            value: e.number.unwrap_or(f64::NAN),
            expected: format!(
                "a value in its plausible range [{}, {}] ({}: {})",
                e.annotation.lo,
                e.annotation.hi,
                e.annotation.kind.word(),
                e.annotation.detail
            ),
        });
    }
    Ok(all)
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// `docs/parameters.md`: every value of every file (`(name, text)`, in the order given) with
/// unit, source and plausible range. Fails as [`check`] does.
pub fn markdown(files: &[(&str, &str)]) -> Result<String, ParamsError> {
    let mut per_file = Vec::new();
    for (name, text) in files {
        per_file.push((*name, check(text, name)?));
    }
    let mut out = String::from(
        "# sailbench parameters\n\n\
         Generated by `sailbench params doc`; a test keeps this file in step with the parameter \
         files. Each value's unit, source and plausible range are written next to it in its file, \
         as a trailing comment `# <unit> | <kind>: <detail> | [lo, hi] | <note>`; the loaders \
         ignore comments and check their own validity ranges, and `sailbench params check` \
         fails when a value lies outside its plausible range.\n\n\
         Kinds of source: **paper** (the seed paper, where it says so), **datasheet** (a \
         component's datasheet), **estimate** (a physical estimate, its basis given), **fitted** \
         (by the command and on the data named), **setting** (a choice of the bench with no \
         physical counterpart), **tuned** (set by hand for the behaviour it produces; the only \
         kind allowed outside its plausible range, and then listed below).\n\n",
    );
    out.push_str("| file | values | paper | datasheet | estimate | fitted | setting | tuned |\n");
    out.push_str("|---|---|---|---|---|---|---|---|\n");
    for (name, all) in &per_file {
        let n = |k: SourceKind| all.iter().filter(|e| e.annotation.kind == k).count();
        out.push_str(&format!(
            "| `{name}` | {} | {} | {} | {} | {} | {} | {} |\n",
            all.len(),
            n(SourceKind::Paper),
            n(SourceKind::Datasheet),
            n(SourceKind::Estimate),
            n(SourceKind::Fitted),
            n(SourceKind::Setting),
            n(SourceKind::Tuned)
        ));
    }
    out.push_str("\n## Outside their plausible range\n\n");
    let outside: Vec<String> = per_file
        .iter()
        .flat_map(|(name, all)| {
            all.iter().filter(|e| !e.plausible()).map(move |e| {
                format!(
                    "- `{name}` `{}` = {}, plausible [{}, {}]: {}\n",
                    e.key, e.value, e.annotation.lo, e.annotation.hi, e.annotation.detail
                )
            })
        })
        .collect();
    if outside.is_empty() {
        out.push_str("None.\n");
    } else {
        out.push_str(&outside.concat());
    }
    for (name, all) in &per_file {
        out.push_str(&format!(
            "\n## `{name}`\n\n| key | value | unit | source | plausible range | note |\n|---|---|---|---|---|---|\n"
        ));
        for e in all {
            let a = &e.annotation;
            out.push_str(&format!(
                "| `{}` | {} | {} | {}: {} | [{}, {}] | {} |\n",
                e.key,
                cell(&e.value),
                cell(&a.unit),
                a.kind.word(),
                cell(&a.detail),
                a.lo,
                a.hi,
                cell(&a.note)
            ));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "# head\n[a]\nx = 0.5   # kg | paper: Table I | [0.1, 1] | a mass\n\
        s = \"a # b\"  # - | setting: a name | [0, 0]\n\
        [[c]]\ny = 2 # m | estimate: a ruler | [1, 3]\n[[c]]\ny = 4 # m | estimate: a ruler | [1, 3]\n";

    #[test]
    fn reads_every_value_with_its_annotation() {
        let e = entries(TEXT, "t.toml").expect("entries");
        let keys: Vec<&str> = e.iter().map(|e| e.key.as_str()).collect();
        assert_eq!(keys, ["a.x", "a.s", "c[0].y", "c[1].y"]);
        assert_eq!(e[0].number, Some(0.5));
        assert_eq!(e[0].annotation.kind, SourceKind::Paper);
        assert_eq!(e[0].annotation.note, "a mass");
        assert_eq!(e[1].number, None);
        assert!(e[..3].iter().all(Entry::plausible) && !e[3].plausible());
        let err = check(TEXT, "t.toml")
            .expect_err("c[1].y is out")
            .to_string();
        assert!(err.contains("c[1].y") && err.contains("[1, 3]"), "{err}");
    }

    #[test]
    fn a_missing_or_bad_annotation_names_the_key() {
        for (text, why) in [
            ("x = 1\n", "there is none"),
            ("x = 1 # kg | paper | [0, 2]\n", "no `<kind>: <detail>`"),
            ("x = 1 # kg | guess: me | [0, 2]\n", "none of paper"),
            ("x = 1 # kg | paper: p | [2, 0]\n", "lo <= hi"),
            ("x = 1 # kg | paper: p\n", "no plausible range"),
        ] {
            let e = entries(text, "f.toml").expect_err(text).to_string();
            assert!(
                e.contains("f.toml") && e.contains("`x`") && e.contains(why),
                "{e}"
            );
        }
    }

    #[test]
    fn render_reads_back() {
        let a = Annotation::parse("# W | fitted: `cmd` on data | [0.5, 4] | power").unwrap();
        assert_eq!(Annotation::parse(&a.render()).unwrap(), a);
        let md = markdown(&[("t.toml", "x = 1 # W | fitted: a | b | [0, 2]\n")]);
        assert!(
            md.is_err(),
            "`a | b` splits the source: the range is then `b`"
        );
        let md = markdown(&[("t.toml", "x = 1 # W | fitted: cmd | [0, 2] | n\n")]).unwrap();
        assert!(
            md.contains("| `x` | 1 | W | fitted: cmd | [0, 2] | n |"),
            "{md}"
        );
        assert!(
            md.contains("## Outside their plausible range\n\nNone."),
            "{md}"
        );
        let tuned = "x = 3 # m | tuned: by hand | [0, 2]\n";
        assert!(check(&tuned.replace("tuned", "estimate"), "t.toml").is_err());
        let md = markdown(&[("t.toml", tuned)]).expect("a tuned value may lie outside");
        assert!(
            md.contains("- `t.toml` `x` = 3, plausible [0, 2]: by hand"),
            "{md}"
        );
    }
}
