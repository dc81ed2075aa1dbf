//! `sailbench campaign`, `report`, `scenario` and `calibrate` as an operator runs them.

use crate::common;

use std::path::Path;
use std::time::Duration;

use common::*;
use sailbench_params::ParamsFile;

const T: Duration = Duration::from_secs(300);

fn scenario(dir: &Path, name: &str, body: &str) -> String {
    let text = format!("name = \"{name}\"\n{body}");
    write_file(dir, &format!("{name}.toml"), &text)
        .display()
        .to_string()
}

const SMALL: &str =
    "[runs]\ntheta_deg = [40, 50]\nloops = 2\nseeds = [1, 2, 3]\n[outputs]\nseries_rate_hz = 2.0\n";

#[test]
fn a_campaign_writes_runs_and_a_summary_and_resumes_after_a_kill() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), "small", SMALL);
    let clean = tmp.path().join("clean");
    succeeded(campaign(&sc, &clean, &[]));
    let summary: serde_json::Value =
        serde_json::from_str(&read_text(&clean.join("summary.json"))).expect("json");
    assert_eq!(summary["runs"], 6);
    for t in ["40", "50"] {
        let th = &summary["by_theta"][t];
        for k in ["energy_per_loop_j", "total_energy_j", "tacking_energy_j"] {
            assert!(th[k]["mean"].as_f64().expect(k) > 0.0, "{k}: {th}");
            assert!(th[k]["sd"].as_f64().is_some(), "{k} sd");
        }
        assert!(th["tacks_per_loop_mode"].as_u64().is_some());
        assert!(th["loop_time_s"]["mean"].as_f64().unwrap() > 20.0);
        assert!(th["stall_time_s"]["mean"].as_f64().is_some());
        assert_eq!(th["finished"], 3);
        assert!(th["left_pool"].as_u64().is_some());
    }
    let run_dir = clean.join("runs/theta40_s1");
    let loops = read_text(&run_dir.join("loops.csv"));
    assert!(
        loops.starts_with("index,time_s,energy_j,tacks,stall_s,distance_m,motor_s"),
        "{loops}"
    );
    assert_eq!(loops.lines().count(), 3, "header and two loops");
    let series = read_text(&run_dir.join("series.csv"));
    assert!(series
        .lines()
        .next()
        .unwrap()
        .contains("x_m,y_m,heading_deg"));
    assert!(series.lines().count() > 50);
    assert!(read_text(&run_dir.join("tacks.csv")).starts_with("index,energy_j"));
    // The logbook beside them: a tack's costs and a leg's, a row each.
    let tacks = read_text(&run_dir.join("tacks.csv"));
    assert!(
        tacks.starts_with("index,energy_j,loop_index,kind,to,start_s,entry_speed_m_s,motor_s"),
        "{tacks}"
    );
    let loop_tacks: u64 = loops
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap().parse::<u64>().unwrap())
        .sum();
    let kinds: Vec<&str> = tacks
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(3).unwrap())
        .collect();
    assert!(kinds.len() as u64 >= loop_tacks, "{tacks}");
    assert_eq!(
        kinds.iter().filter(|k| **k == "beam_reach").count(),
        2,
        "one beam-reach turn a loop: {tacks}"
    );
    let legs = read_text(&run_dir.join("legs.csv"));
    assert!(
        legs.starts_with(
            "loop_index,leg,start_s,time_s,windward_m,leeway_deg,stall_s,stop_s,stop_events"
        ),
        "{legs}"
    );
    assert!(
        legs.contains(",CloseHauledLeft,") && legs.contains(",ToLeftBar,"),
        "{legs}"
    );
    for th in ["40", "50"] {
        let th = &summary["by_theta"][th];
        let switches = th["theta_switches_per_loop_mode"].as_u64().unwrap();
        assert_eq!(
            switches + 1,
            th["tacks_per_loop_mode"].as_u64().unwrap(),
            "{th}"
        );
        assert_eq!(
            th["tacks_per_loop_counts"]
                .as_object()
                .unwrap()
                .values()
                .map(|v| v.as_u64().unwrap())
                .sum::<u64>(),
            6,
            "{th}"
        );
    }
    assert!(read_text(&clean.join("results.csv")).lines().count() == 7);
    // Every run leaves its MCAP recording, readable to the end.
    let mcap = run_dir.join("run.mcap").display().to_string();
    let out = run(&s(&["log", "check", &mcap]), T);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && text.contains("nav/state"),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // ... noting when the run started by the wall clock (its messages keep sim time).
    let rec = sailbench_recorder::read_file(&run_dir.join("run.mcap")).expect("recording");
    assert!(
        rec.wall_clock_start_unix_ns().is_some(),
        "{:?}",
        rec.metadata
    );
    assert!(text.contains("wall-clock start 20"), "{text}");

    // Interrupted: one job, killed once the first run is on disk, then run again.
    let resumed = tmp.path().join("resumed");
    let args = s(&[
        "campaign",
        &sc,
        "--out",
        &resumed.display().to_string(),
        "--quiet",
        "--jobs",
        "1",
    ]);
    let mut g = Guard::spawn(sailbench(&args));
    let first = wait_for(T, || {
        std::fs::read_dir(resumed.join("runs")).ok().and_then(|d| {
            d.flatten()
                .find(|e| e.path().join("record.json").exists())
                .map(|e| e.path())
        })
    })
    .expect("a first run finished");
    let kept = read_text(&first.join("record.json"));
    if let Some(c) = g.0.as_mut() {
        c.kill().expect("kill");
        c.wait().expect("wait");
    }
    let out = run(&args, T);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        !err.contains("0 kept from before"),
        "the finished run must be kept: {err}"
    );
    assert_eq!(
        read_text(&first.join("record.json")),
        kept,
        "a kept run is not sailed again"
    );
    assert_eq!(
        read_text(&resumed.join("summary.json")).replace("resumed", "clean"),
        read_text(&clean.join("summary.json"))
    );
    assert_eq!(
        read_text(&resumed.join("results.json")),
        read_text(&clean.join("results.json"))
    );

    // A directory of another campaign is refused, naming both.
    let other = scenario(tmp.path(), "other", "[runs]\ntheta_deg = [45]\nloops = 1\n");
    let out = campaign(&other, &clean, &[]);
    assert!(
        !out.status.success(),
        "another campaign's directory was taken"
    );
    assert_names(
        &String::from_utf8_lossy(&out.stderr),
        &["campaign.json", "'small'", "'other'"],
    );

    // The report: Table I next to the paper, the figures in SVG and PNG, the fits.
    let reference = repo_path("scenarios/reference/paper-table1.toml")
        .display()
        .to_string();
    let out = run_ok(
        &s(&[
            "report",
            &clean.display().to_string(),
            "--reference",
            &reference,
        ]),
        T,
    );
    let md = String::from_utf8_lossy(&out.stdout);
    assert!(md.contains("| 40 | 3 |") && md.contains("| 234 |"), "{md}");
    assert!(md.contains("R²") && md.contains("cruise energy"), "{md}");
    for f in [
        "fig8_trajectories",
        "fig9_one_loop",
        "fig10_cumulative_energy",
        "fig11_power_one_loop",
        "fig12_energy_vs_theta",
        "ground_per_leg",
    ] {
        let svg = read_text(&clean.join(format!("report/{f}.svg")));
        assert!(
            svg.contains("<svg") && (svg.contains("<polyline") || svg.contains("<path")),
            "{f}.svg"
        );
        let png = std::fs::read(clean.join(format!("report/{f}.png"))).expect("png");
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{f}.png");
    }
    // Fig. 12 marks the paper's values on both panels: energy per loop and per tack.
    let fig12 = read_text(&clean.join("report/fig12_energy_vs_theta.svg"));
    assert_eq!(
        fig12.matches("\npaper\n</text>").count(),
        2,
        "fig12 legends"
    );
    // The long run per loop and per metre, and which one the paper's question is about.
    assert!(
        md.contains("| per loop (J) | per metre (J/m) |") && md.contains("answered per loop"),
        "{md}"
    );
    // Ground per close-hauled leg beside the bare geometry, and the stop events by loop.
    assert!(
        md.contains("## Ground to windward per close-hauled leg")
            && md.contains("× cot θ (m) | ratio |"),
        "{md}"
    );
    assert!(
        md.contains("## Stop events per loop") && md.contains("| loop 1 |"),
        "{md}"
    );
    assert!(md.contains("| P(argmin = θ) |"), "{md}");
    let table = read_text(&clean.join("report/table1.csv"));
    assert!(
        table.starts_with("theta_deg,runs,total_energy_j_mean"),
        "{table}"
    );
    assert_eq!(table.lines().count(), 3);
    let fits = read_text(&clean.join("report/fits.csv"));
    assert_eq!(fits.lines().count(), 3, "{fits}");
}

#[test]
fn a_failed_run_is_reported_while_the_others_finish() {
    let tmp = tempfile::tempdir().expect("tmp");
    let body = "[runs]\ntheta_deg = [40]\nloops = 1\nseeds = [1, 2]\n[stop]\ntime_limit_s = 200.0\n\
                [[faults]]\nkind = \"kill_service\"\nservice = \"course\"\nat_s = 5.0\nonly = { seeds = [2] }\n";
    let sc = scenario(tmp.path(), "killed", body);
    let dir = tmp.path().join("out");
    let out = campaign(&sc, &dir, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("failed: theta40_s2"), "{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&read_text(&dir.join("summary.json"))).unwrap();
    assert_eq!(summary["by_theta"]["40"]["finished"], 1, "{summary}");
    assert_eq!(summary["failed"][0]["id"], "theta40_s2");
    assert!(dir.join("runs/theta40_s1/record.json").exists());
}

#[test]
fn scenario_check_and_schema_speak_to_the_operator() {
    let out = run(
        &s(&[
            "scenario",
            "check",
            &repo_path("scenarios/paper-theta-sweep.toml")
                .display()
                .to_string(),
        ]),
        T,
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && text.contains("40 runs"), "{text}");
    let tmp = tempfile::tempdir().expect("tmp");
    let bad = scenario(tmp.path(), "bad", "[runs]\ntheta_deg = [40]\nloops = 0\n");
    run_refused(
        &s(&["scenario", "check", &bad]),
        T,
        &["bad.toml", "runs.loops", "0"],
    );
    let out = run(&s(&["scenario", "schema"]), T);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("schema is JSON");
    assert!(v["properties"]["runs"].is_object());
}

#[test]
fn calibrate_from_a_series_writes_a_valid_electrical_file() {
    let tmp = tempfile::tempdir().expect("tmp");
    let series = tmp.path().join("series.csv");
    let text = sailbench_studies::calibrate::synthetic_series(100, 0.6, 3.0, 12.0, 1.5);
    std::fs::write(&series, text).unwrap();
    let out_file = tmp.path().join("electrical.toml");
    run_ok(
        &s(&[
            "calibrate",
            "--series",
            &series.display().to_string(),
            "--electrical",
            &repo_path("services/sensors/params/electrical.toml")
                .display()
                .to_string(),
            "--out",
            &out_file.display().to_string(),
        ]),
        T,
    );
    let e = sailbench_sensors::ElectricalParams::load(&out_file).expect("valid electrical file");
    assert!(
        (e.load.electronics_w - 3.0).abs() < 1e-3 && (e.load.motor_full_duty_w - 12.0).abs() < 1e-3,
        "{e:?}"
    );
    assert!(read_text(&out_file).starts_with("# calibrated: `sailbench calibrate --series"));
}

#[test]
fn a_check_of_fifty_thousand_runs_fits_in_a_hundred_megabytes() {
    // 5 angles x 10 000 repetitions, within the documented limits. Planned compactly, the
    // check needs some 20 MB; a run's built setup is ~220 kB, so building them all would
    // need 11 GB. The child's data segment is capped at 100 MiB: over it, allocation fails
    // and the check aborts.
    let (_dir, f) = temp_file(
        "many.toml",
        "name = \"many\"\n[runs]\ntheta_deg = [35, 40, 45, 50, 55]\nloops = 5\nrepetitions = 10000\n",
    );
    let mut cmd = sailbench(&s(&["scenario", "check", &f.display().to_string()]));
    // SAFETY: the closure runs in the forked child before exec and only calls setrlimit,
    // which is async-signal-safe.
    unsafe {
        std::os::unix::process::CommandExt::pre_exec(&mut cmd, || {
            let cap = libc::rlimit {
                rlim_cur: 100 << 20,
                rlim_max: 100 << 20,
            };
            if libc::setrlimit(libc::RLIMIT_DATA, &cap) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let out = Guard::spawn(cmd).wait_output(T);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("50000 runs"),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
