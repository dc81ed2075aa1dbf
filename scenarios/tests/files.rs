//! Every shipped scenario loads; bad scenarios get errors that name file, key, value and
//! what was expected.

use std::path::{Path, PathBuf};

use crate::common;
use sailbench_params::testing::assert_mentions;
use sailbench_params::ParamsFile;
use sailbench_scenarios::{Campaign, Scenario};

fn shipped() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("scenarios dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml") && !p.ends_with("Cargo.toml"))
        .collect();
    v.sort();
    v
}

#[test]
fn every_shipped_scenario_loads_with_its_runs() {
    let files = shipped();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for want in [
        "paper-theta-sweep.toml",
        "wind-speed-sweep.toml",
        "faults.toml",
    ] {
        assert!(
            names.iter().any(|n| n == want),
            "{want} missing from {names:?}"
        );
    }
    for f in &files {
        let c = Campaign::load(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let s = &c.scenario;
        let winds = s.runs.wind_speed_m_s.as_ref().map_or(1, Vec::len);
        let duties = s.runs.motor_duty.as_ref().map_or(1, Vec::len);
        let bounds = s.runs.motor_bound_deg.as_ref().map_or(1, Vec::len);
        assert_eq!(
            c.runs.len(),
            s.runs.theta_deg.len() * winds * duties * bounds * s.seeds().len(),
            "{}",
            f.display()
        );
        let mut ids: Vec<String> = c.runs.keys().map(|r| r.id).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), c.runs.len(), "run ids must be unique");
    }
    let paper = Campaign::load(
        &files[files
            .iter()
            .position(|p| p.ends_with("paper-theta-sweep.toml"))
            .unwrap()],
    )
    .unwrap();
    assert_eq!(
        paper.scenario.runs.theta_deg,
        vec![35.0, 40.0, 45.0, 50.0, 55.0]
    );
    assert_eq!(paper.scenario.runs.loops, 5);
    assert!(paper.scenario.seeds().len() >= 8);
}

fn err(text: &str) -> String {
    Scenario::from_toml_str(text, "bad.toml")
        .expect_err("must be rejected")
        .to_string()
}

const GOOD: &str = "name = \"t\"\n[runs]\ntheta_deg = [40]\n";

#[test]
fn bad_scenarios_name_file_key_value_and_expectation() {
    assert!(Scenario::from_toml_str(GOOD, "good.toml").is_ok());
    let fault = |body: &str| format!("{GOOD}[[faults]]\n{body}");
    let gust = "kind = \"gust\"\nstart_s = 1.0\nduration_s = 2.0\n";
    // Each bad file, and what its error must name.
    let cases: Vec<(String, &[&str])> = vec![
        (
            "name = \"t\"\nthetas = 3\n[runs]\ntheta_deg = [40]\n".into(),
            &["bad.toml", "thetas", "expected"],
        ),
        (
            "name = \"t\"\n[runs]\ntheta_deg = [40, 95]\n".into(),
            &["runs.theta_deg[1]", "95", "(0, 90)"],
        ),
        (
            "name = \"t\"\n[runs]\ntheta_deg = [40]\nseeds = [1]\nrepetitions = 3\n".into(),
            &["runs.repetitions", "not both"],
        ),
        (
            fault("kind = \"message_drop\"\ntopic = \"sensors/compas\"\nrate = 0.1\n"),
            &["faults[0].topic", "sensors/compas", "sensors/compass"],
        ),
        (
            fault("kind = \"kill_service\"\nservice = \"helm\"\nat_s = 3.0\n"),
            &["faults[0].service", "helm", "rudder"],
        ),
        (
            fault("kind = \"camera_blackout\"\nfrom_s = 20.0\nuntil_s = 10.0\n"),
            &["faults[0].until_s", "10", "after"],
        ),
        (fault("kind = \"meteor\"\n"), &["bad.toml", "meteor"]),
        (
            fault(&format!("{gust}only = {{ theta_deg = [45] }}\n")),
            &["faults[0].only.theta_deg", "45"],
        ),
        // Two entries naming one run: it would be sailed twice into one directory.
        (
            "name = \"t\"\n[runs]\ntheta_deg = [35, 40, 40.0]\n".into(),
            &["runs.theta_deg[2]", "runs.theta_deg[1] is 40"],
        ),
        (
            "name = \"t\"\n[runs]\ntheta_deg = [40]\nseeds = [1, 2, 1]\n".into(),
            &["runs.seeds[2]", "runs.seeds[0] is 1"],
        ),
        (
            "name = \"t\"\n[runs]\ntheta_deg = [40]\nwind_speed_m_s = [1.3, 1.301]\n".into(),
            &["runs.wind_speed_m_s[1]", "1.30"],
        ),
        // An unknown key inside a fault names that key and its value, not the whole table.
        (
            fault(&format!("{gust}[[faults]]\n{gust}speed_delta = 0.4\n")),
            &["faults[1].speed_delta", "0.4", "speed_delta_m_s"],
        ),
        (
            "name = \"t\"\n[runs]\ntheta_deg = [40]\n[stop]\ntime_limit_s = -1.0\n".into(),
            &["stop.time_limit_s", "-1"],
        ),
    ];
    for (text, names) in &cases {
        let e = err(text);
        assert!(names.iter().all(|n| e.contains(n)), "{names:?} in {e}");
    }
    let dir = tempfile::tempdir().expect("dir");
    let scenario = "name = \"t\"\nrig = \"moon\"\n[runs]\ntheta_deg = [40]\n";
    let moon = common::write(dir.path(), "moon.toml", scenario);
    let e = sailbench_scenarios::Campaign::load(&moon)
        .expect_err("unknown rig")
        .to_string();
    assert_mentions(&e, &["moon.toml", "`rig`", "moon", "local-processes"]);
}

#[test]
fn a_missing_parameter_file_is_named_relative_to_the_scenario() {
    let dir = tempfile::tempdir().expect("tmp");
    let scenario = format!("{GOOD}[boat]\nelectrical = \"nope/electrical.toml\"\n");
    let f = common::write(dir.path(), "s.toml", &scenario);
    let e = Campaign::load(&f).expect_err("missing file").to_string();
    assert_mentions(
        &e,
        &[
            "s.toml",
            "boat.electrical",
            "nope/electrical.toml",
            "No such file",
        ],
    );
    // A FIFO or a device is refused before it is opened (reading it would hang or never
    // end), naming the key.
    let fifo = dir.path().join("fifo");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.expect("mkfifo").success());
    for (key, value, what) in [
        ("controller", "fifo", "a FIFO"),
        ("force_map", "/dev/zero", "a device"),
    ] {
        std::fs::write(&f, format!("{GOOD}[boat]\n{key} = \"{value}\"\n")).unwrap();
        let e = Campaign::load(&f)
            .expect_err("not a regular file")
            .to_string();
        assert_mentions(&e, &[&format!("boat.{key}"), value, what]);
    }
    std::fs::write(&f, format!("{GOOD}[course]\nmiddle_bar_x_m = 9.5\n")).unwrap();
    let e = Campaign::load(&f)
        .expect_err("bar outside the pool")
        .to_string();
    assert_mentions(&e, &["course.middle_bar_x_m", "9.5"]);
}

#[test]
fn the_schema_describes_every_section() {
    let s: serde_json::Value = serde_json::from_str(&sailbench_scenarios::schema()).expect("json");
    let props = s["properties"].as_object().expect("properties");
    for k in [
        "name", "rig", "boat", "course", "wind", "runs", "stop", "faults", "outputs",
    ] {
        assert!(props.contains_key(k), "schema lacks {k}");
    }
    let text = sailbench_scenarios::schema();
    for kind in [
        "camera_blackout",
        "compass_bias_step",
        "gust",
        "message_drop",
        "kill_service",
    ] {
        assert!(text.contains(kind), "schema lacks fault kind {kind}");
    }
}

#[test]
fn the_default_boat_is_the_shipped_files() {
    // A scenario naming no file must sail what `sailbench sail` sails from the repo's files.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let c = sailbench_control::ControllerConfig::load(
        root.join("services/control/params/controller.toml"),
    )
    .unwrap();
    assert_eq!(c, sailbench_control::ControllerConfig::shipped());
    // hil-rigs' own test holds hil-rigs/maps/forward-force.csv to the generated map, which
    // is what a scenario naming no map sails with.
}
