//! `sailbench explore`: the committed smoke result set is rerun byte for byte from its seed,
//! a search resumes without resailing what it kept, and a directory made from another ranges
//! file or seed is refused. Every search writes into its own temporary directory.

use std::path::{Path, PathBuf};

use sailbench_studies::explore::{self, Manifest, Outcome, Request};

use crate::common::root;

fn smoke() -> PathBuf {
    root().join("scenarios/explore/smoke")
}

/// The committed smoke set's manifest (its seed and draw count).
fn committed() -> Manifest {
    let text = std::fs::read_to_string(smoke().join("result/manifest.json")).expect("committed");
    serde_json::from_str(&text).expect("a manifest")
}

/// The smoke set's first draw sailed into a directory of its own: the committed manifest,
/// that directory and the smoke ranges file.
fn one_draw() -> (Manifest, tempfile::TempDir, PathBuf) {
    let m = committed();
    let dir = tempfile::tempdir().expect("a temporary directory");
    let ranges = smoke().join("ranges.toml");
    search(dir.path(), &ranges, m.seed, 1).expect("one draw");
    (m, dir, ranges)
}

fn search(out: &Path, ranges: &Path, seed: u64, draws: usize) -> Result<Outcome, String> {
    explore::run(&Request {
        scenario: smoke().join("scenario.toml"),
        ranges: ranges.to_path_buf(),
        plausible: root().join("scenarios/ranges/plausible.toml"),
        draws,
        seed,
        out: out.to_path_buf(),
        jobs: 2,
        progress: false,
    })
    .map_err(|e| e.to_string())
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn the_smoke_set_reruns_byte_for_byte_and_resumes_without_resailing() {
    let m = committed();
    assert!(m.draws >= 3, "the committed set has {} draws", m.draws);
    let dir = tempfile::tempdir().expect("a temporary directory");
    let ranges = smoke().join("ranges.toml");
    let first = search(dir.path(), &ranges, m.seed, 2).expect("the first two draws");
    assert_eq!((first.kept, first.sailed, first.total), (0, 2, 2));
    let rest = search(dir.path(), &ranges, m.seed, m.draws).expect("the rest");
    assert_eq!(
        (rest.kept, rest.sailed, rest.total),
        (2, m.draws - 2, m.draws),
        "the two draws kept are not sailed again"
    );
    for f in ["draws.csv", "results.csv"] {
        assert_eq!(
            read(&dir.path().join(f)),
            read(&smoke().join("result").join(f)),
            "{f} of a search resumed from 2 draws against the committed fresh search"
        );
    }
    // Rerun complete: nothing left to sail, nothing changed.
    let again = search(dir.path(), &ranges, m.seed, m.draws).expect("a rerun");
    assert_eq!((again.kept, again.sailed), (m.draws, 0));
    assert_eq!(
        read(&dir.path().join("results.csv")),
        read(&smoke().join("result/results.csv"))
    );
}

#[test]
fn a_row_cut_short_is_sailed_again_and_a_kept_row_is_not() {
    let (m, dir, ranges) = one_draw();
    let results = dir.path().join("results.csv");
    let text = read(&results);
    let row0 = text.lines().nth(1).expect("draw 0's row").to_owned();
    // Draw 0's row marked (a resailed draw would lose the mark), then half a row of draw 1,
    // as an interrupted append leaves it.
    let header = text.lines().next().expect("a header").to_owned();
    let cells: Vec<&str> = row0.split(',').collect();
    let mut mark = cells.clone();
    mark[1] = "12345.0000";
    let mark = mark.join(",");
    let torn: String = format!("1,{}", &cells[1][..2]);
    std::fs::write(&results, format!("{header}\n{mark}\n{torn}")).expect("written");
    let o = search(dir.path(), &ranges, m.seed, 2).expect("resumed");
    assert_eq!((o.kept, o.sailed, o.total), (1, 1, 2));
    let after = read(&results);
    let mut lines = after.lines();
    assert_eq!(lines.next(), Some(header.as_str()));
    assert_eq!(
        lines.next(),
        Some(mark.as_str()),
        "the kept row is not resailed"
    );
    let committed_row1 = read(&smoke().join("result/results.csv"))
        .lines()
        .nth(2)
        .expect("draw 1 committed")
        .to_owned();
    assert_eq!(
        lines.next(),
        Some(committed_row1.as_str()),
        "draw 1 sailed whole"
    );
}

#[test]
fn a_directory_of_another_seed_or_ranges_file_is_refused() {
    let (m, dir, ranges) = one_draw();
    let before = read(&dir.path().join("results.csv"));
    let e = search(dir.path(), &ranges, m.seed + 1, 1).expect_err("another seed");
    assert!(e.contains("seed") && e.contains("refusing"), "{e}");
    let other = dir.path().join("other-ranges.toml");
    std::fs::write(&other, read(&ranges).replace("hi = 5.0", "hi = 4.9")).expect("written");
    let e = search(dir.path(), &other, m.seed, 1).expect_err("another ranges file");
    assert!(e.contains("ranges file") && e.contains("refusing"), "{e}");
    assert_eq!(
        read(&dir.path().join("results.csv")),
        before,
        "nothing recorded lost"
    );
}

#[test]
fn a_bad_ranges_file_is_refused_before_anything_is_sailed() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    let bad = dir.path().join("bad.toml");
    std::fs::write(
        &bad,
        "[[draw]]\nkey = \"boat.motor.max_thrust_n\"\nlo = 0.1\nhi = 0.5\nscale = \"uniform\"\n",
    )
    .expect("written");
    let out = dir.path().join("out");
    let e = search(&out, &bad, 1, 1).expect_err("0.1 N is below the plausible 0.2");
    assert!(
        e.contains("bad.toml") && e.contains("boat.motor.max_thrust_n"),
        "{e}"
    );
    assert!(!out.join("results.csv").exists(), "nothing sailed");
}

#[test]
fn summarize_counts_the_committed_smoke_set() {
    let dir = smoke().join("result");
    let reference = sailbench_studies::report::Reference::load(
        &root().join("scenarios/reference/paper-table1.toml"),
    )
    .expect("the paper's table");
    let t = explore::tally(&dir, &reference).expect("a tally");
    // Counted again from the CSV's argmin column.
    let text = read(&dir.join("results.csv"));
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "argmin_deg")
        .expect("argmin_deg");
    let cheapest: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .nth(col)
                .expect("a cell")
                .parse()
                .expect("an angle")
        })
        .collect();
    assert_eq!(t.draws, cheapest.len());
    for (theta, n) in &t.argmin {
        assert_eq!(
            *n,
            cheapest.iter().filter(|c| *c == theta).count(),
            "{theta}"
        );
    }
    // The finished draws' argmin is the same count over those draws only.
    assert_eq!(t.finished + t.unfinished, t.draws);
    let finished_wins: usize = t.argmin_finished.iter().map(|p| p.1).sum();
    assert!(finished_wins <= t.finished, "{:?}", t.argmin_finished);
    for ((a, all), (b, done)) in t.argmin.iter().zip(&t.argmin_finished) {
        assert!(a == b && done <= all, "{a}: {done} of {all}");
    }
    let md = explore::markdown(&t, "paper-table1.toml");
    assert!(
        md.contains("P(argmin = θ)") && md.contains("e35_minus_e40_j"),
        "{md}"
    );
    let row = format!("the {} draws whose runs all finished |", t.finished);
    assert!(md.contains(&row), "{md}");
}

#[test]
fn the_plausible_file_holds_every_parameter_files_plausible_range_and_no_other() {
    // Frozen from the annotations of the shipped parameter files: a value added to one of them
    // (or a range changed there) must be added here too, and a range here must be the file's.
    let text = std::fs::read_to_string(root().join("scenarios/ranges/plausible.toml"))
        .expect("the plausible file");
    let file: explore::PlausibleFile = toml::from_str(&text).expect("a plausible file");
    let mut frozen: std::collections::BTreeMap<String, (f64, f64)> = file
        .value
        .iter()
        .map(|v| (v.key.clone(), (v.lo, v.hi)))
        .collect();
    for (prefix, path) in [
        ("boat", "services/physics/params/boat.toml"),
        ("pool", "services/physics/params/pool.toml"),
        ("controller", "services/control/params/controller.toml"),
        ("electrical", "services/sensors/params/electrical.toml"),
    ] {
        let text = std::fs::read_to_string(root().join(path)).expect("a shipped file");
        let entries = sailbench_params::provenance::entries(&text, path).expect("annotated");
        for e in entries.iter().filter(|e| e.number.is_some()) {
            let key = format!("{prefix}.{}", e.key);
            let a = &e.annotation;
            assert_eq!(
                frozen.remove(&key),
                Some((a.lo, a.hi)),
                "{key}: the plausible file lacks it or holds another range than {path}'s"
            );
        }
    }
    assert!(
        frozen.is_empty(),
        "keys no parameter file has: {:?}",
        frozen.keys()
    );
}
