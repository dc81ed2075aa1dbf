//! Hostile inputs: the live view's front door (slowloris clients, a flood of connections, a
//! subscribe of 100 000 entries), `put`'s message (unknown fields, duties out of range) and a
//! `kill_service` fault after the run's time limit (issue 35, defects 7 and 10).

use sailbench_scenarios::Scenario;

/// A scenario of one run at theta 40 with a time limit of `limit_s` s and `faults` after it.
fn scenario(limit_s: f64, faults: &str) -> String {
    format!("name = \"t\"\n[runs]\ntheta_deg = [40]\n[stop]\ntime_limit_s = {limit_s}\n{faults}")
}

#[test]
fn a_kill_after_the_runs_time_limit_is_refused_by_name() {
    let kill = |at_s: f64| {
        format!("[[faults]]\nkind = \"kill_service\"\nservice = \"sail\"\nat_s = {at_s}\n")
    };
    let e = Scenario::from_toml_str(&scenario(100.0, &kill(150.0)), "late.toml")
        .expect_err("a kill at 150 s in a run of 100 s was accepted")
        .to_string();
    for want in ["late.toml", "faults[0].at_s", "150", "limit of 100 s"] {
        assert!(e.contains(want), "no {want:?} in: {e}");
    }
    // At the limit itself the run is over too.
    assert!(Scenario::from_toml_str(&scenario(100.0, &kill(100.0)), "at.toml").is_err());
    // Before it, the kill stands.
    Scenario::from_toml_str(&scenario(100.0, &kill(99.5)), "early.toml").expect("kill at 99.5 s");
}

use std::time::Duration;

use crate::common::*;

#[test]
fn put_refuses_an_unknown_field_and_a_duty_out_of_range_by_name() {
    let space = IoxSpace::new("put");
    for (json, want) in [
        (
            r#"{"left_duty":0.5,"rigth_duty":0.5}"#,
            vec!["rigth_duty", "right_duty"],
        ),
        (
            r#"{"left_duty":5,"right_duty":0}"#,
            vec!["left_duty", "5", "[0, 1]"],
        ),
        (
            r#"{"left_duty":0,"right_duty":-3}"#,
            vec!["right_duty", "-3", "[0, 1]"],
        ),
    ] {
        let mut args = s(&["put", "motor/cmd", json, "--settle-ms", "0"]);
        args.extend(space.flags("put"));
        let out = Guard::spawn(sailbench(&args)).wait_output(Duration::from_secs(60));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "put {json} was accepted: {err}");
        assert!(
            String::from_utf8_lossy(&out.stdout).is_empty(),
            "put {json} published"
        );
        for w in want.iter().chain(&["motor/cmd"]) {
            assert!(err.contains(w), "put {json}: no {w:?} in: {err}");
        }
    }
}
