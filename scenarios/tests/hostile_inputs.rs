//! The scenario reader and the campaign's record reader on hostile input: random text, the
//! shipped scenarios mutated (bit flips, cuts, repeated spans, forged lengths, numbers
//! replaced by 2^60, 1e308, NaN, ...), and records mutated the same way. Each read returns
//! a named error or a value, without a panic, within a bounded time, and never asks for a
//! block much larger than its input (`tests/support/bounded.rs`).

#[path = "../../tests/support/bounded.rs"]
mod bounded;

#[global_allocator]
static ALLOC: bounded::Largest = bounded::Largest;

use std::path::{Path, PathBuf};

use bounded::{guarded, text_mutations, Broken};
use proptest::prelude::*;
use sailbench_params::ParamsFile;
use sailbench_rigs::Layout;
use sailbench_scenarios::campaign::read_result;
use sailbench_scenarios::Scenario;

/// The shipped scenario files, as text.
fn shipped() -> &'static [(String, String)] {
    static FILES: std::sync::OnceLock<Vec<(String, String)>> = std::sync::OnceLock::new();
    FILES.get_or_init(|| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut v: Vec<(String, String)> = std::fs::read_dir(dir)
            .expect("scenarios dir")
            .map(|e| e.expect("entry").path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml") && !p.ends_with("Cargo.toml"))
            .map(|p| {
                let text = std::fs::read_to_string(&p).expect("read");
                (p.file_name().unwrap().to_string_lossy().into_owned(), text)
            })
            .collect();
        v.sort();
        assert!(v.len() >= 5, "the shipped scenarios: {v:?}");
        v
    })
}

/// Parses and checks `text` as the scenario file `hostile.toml`, then checks its faults
/// against the one-process rig. Ok(()) when accepted; the error's text otherwise, which must
/// name the file.
fn check_scenario(text: String) -> Result<Result<(), String>, Broken> {
    let len = text.len();
    guarded(len, move || {
        let r = Scenario::from_toml_str(&text, "hostile.toml").and_then(|s| {
            let layout = Layout::resolve("emulated").expect("the shipped rig");
            s.check_faults_on(&layout, "hostile.toml")
        });
        r.map_err(|e| {
            let msg = e.to_string();
            assert!(
                msg.contains("hostile.toml"),
                "the error names the file: {msg}"
            );
            msg
        })
    })
}

#[test]
fn every_shipped_scenario_passes_the_guard() {
    for (name, text) in shipped() {
        assert_eq!(check_scenario(text.clone()), Ok(Ok(())), "{name}");
    }
}

/// Counts and lengths of 2^60 and beyond, where the file holds a count: a named error
/// naming the key, not a plan of 2^60 runs or an allocation of that size.
#[test]
fn a_forged_count_is_a_named_error() {
    let (_, paper) = &shipped()
        .iter()
        .find(|(n, _)| n == "paper-theta-sweep.toml")
        .expect("the paper's scenario");
    for (from, to, key) in [
        (
            "repetitions = 8",
            "repetitions = 1152921504606846976",
            "repetitions",
        ),
        (
            "repetitions = 8",
            "repetitions = 4294967295",
            "runs.repetitions",
        ),
        ("loops = 5", "loops = 1152921504606846976", "loops"),
        ("loops = 5", "loops = 4294967295", "runs.loops"),
    ] {
        assert!(paper.contains(from), "{from}");
        let text = paper.replacen(from, to, 1);
        let e = check_scenario(text)
            .unwrap_or_else(|b| panic!("{to}: {b:?}"))
            .expect_err(to);
        assert!(
            e.contains(key) && e.contains(&to[to.find('=').unwrap() + 2..]),
            "{to}: {e}"
        );
    }
}

/// A minimal valid record as `runs/<id>/record.json` holds it.
fn record_json() -> String {
    serde_json::to_string_pretty(&serde_json::json!({
        "id": "theta40_s1", "wind_m_s": 1.3, "motor_duty": 0.6, "motor_bound_deg": null,
        "theta_deg": 40.0, "seed": 1,
        "loops": [
            {"index": 0, "time_s": 180.5, "energy_j": 410.25, "tacks": 4, "stall_s": 0.0,
             "distance_m": 31.5, "motor_s": 12.0},
            {"index": 1, "time_s": 176.0, "energy_j": 402.0, "tacks": 4, "stall_s": 1.5,
             "distance_m": 30.9, "motor_s": 11.0}
        ],
        "total_energy_j": 812.25, "tacking_energy_per_tack_j": 9.5,
        "tack_energies_j": [9.0, 10.0, 9.5, 9.5, 9.0, 10.0, 9.5, 9.5], "tacks_completed": 8,
        "left_pool": 0, "stall_time_s": 1.5, "distance_m": 62.4, "finished": true,
        "sim_s": 356.5, "stop": "done", "faults": ["gust at 10 s"]
    }))
    .expect("json")
}

/// A campaign directory of its own for one record read.
fn record_dir() -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix("sailbench-hostile-record-")
        .tempdir()
        .expect("tempdir")
}

/// Writes `bytes` as the record of run `theta40_s1` and reads it back. Ok(true) when it
/// was read as a record, Ok(false) when refused with an error naming the file.
fn read_record(bytes: Vec<u8>) -> Result<bool, Broken> {
    let dir = record_dir();
    let out: PathBuf = dir.path().to_path_buf();
    let run = out.join("runs").join("theta40_s1");
    std::fs::create_dir_all(&run).expect("run dir");
    std::fs::write(run.join("record.json"), &bytes).expect("write");
    let len = bytes.len();
    let r = guarded(len, move || match read_result(&out, "theta40_s1") {
        Ok(Some(_)) => true,
        Ok(None) => panic!("a record that is there read as absent"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("record.json"),
                "the error names the file: {msg}"
            );
            false
        }
    });
    drop(dir);
    r
}

#[test]
fn the_valid_record_reads() {
    assert_eq!(read_record(record_json().into_bytes()), Ok(true));
}

proptest! {
    #![proptest_config(bounded::config(256))]

    /// Random text as a scenario file.
    #[test]
    fn random_text_as_a_scenario_never_breaks_the_reader(text in "\\PC{0,600}") {
        let r = check_scenario(text);
        prop_assert!(r.is_ok(), "{:?}", r);
    }

    /// Random lines of `key = value` (the scenario's own keys and sections, with hostile
    /// values), which get past the TOML parser to the checks.
    #[test]
    fn random_keys_and_values_never_break_the_reader(
        lines in proptest::collection::vec(
            (
                proptest::sample::select(vec![
                    "[runs]", "[stop]", "[wind]", "[course]", "[outputs]", "[between_runs]",
                    "[[faults]]", "name", "rig", "theta_deg", "loops", "seeds", "repetitions",
                    "wind_speed_m_s", "motor_duty", "motor_bound_deg", "time_limit_s",
                    "stall_timeout_s", "series_rate_hz", "kind", "at_s", "from_s", "until_s",
                    "cameras", "topic", "service", "rate", "bias_deg", "settle_s",
                ]),
                proptest::sample::select(bounded::HOSTILE_NUMBERS.to_vec()),
                any::<bool>(),
            ),
            1..24,
        ),
    ) {
        let mut text = String::from("name = \"h\"\n");
        for (key, value, list) in lines {
            if key.starts_with('[') {
                text.push_str(key);
            } else if list {
                text.push_str(&format!("{key} = [{value}, 40, {value}]"));
            } else {
                text.push_str(&format!("{key} = {value}"));
            }
            text.push('\n');
        }
        let r = check_scenario(text);
        prop_assert!(r.is_ok(), "{:?}", r);
    }

    /// Each shipped scenario mutated.
    #[test]
    fn a_mutated_scenario_never_breaks_the_reader(
        which in any::<prop::sample::Index>(),
        m in text_mutations(),
    ) {
        let files = shipped();
        let (name, text) = &files[which.index(files.len())];
        let r = check_scenario(m.apply(text));
        prop_assert!(r.is_ok(), "{}: {:?} after {:?}", name, r, m);
    }

    /// Random bytes as a record.
    #[test]
    fn random_bytes_as_a_record_never_break_the_reader(
        bytes in proptest::collection::vec(any::<u8>(), 0..2048),
    ) {
        let r = read_record(bytes);
        prop_assert!(r.is_ok(), "{:?}", r);
    }

    /// A valid record mutated.
    #[test]
    fn a_mutated_record_never_breaks_the_reader(m in text_mutations()) {
        let r = read_record(m.apply(&record_json()).into_bytes());
        prop_assert!(r.is_ok(), "{:?} after {:?}", r, m);
    }
}
