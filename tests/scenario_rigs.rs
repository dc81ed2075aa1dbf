//! Scenario files on every rig, through the one run entry point: a campaign on the process
//! rigs gives the records of one process byte for byte, every fault kind acts on a process
//! rig as in one process (its effect read from the run's recording), and a fault that
//! cannot act on a rig, an unknown rig and a rig without the services a run needs are
//! refused before anything runs.

use crate::common;

use std::path::Path;
use std::time::Duration;

use sailbench_bus_schema::TOPICS;

use common::*;

/// The files of the runs of a campaign directory that must agree, by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for entry in std::fs::read_dir(dir.join("runs")).expect("runs") {
        let run = entry.expect("entry").path();
        for f in ["record.json", "loops.csv", "tacks.csv", "series.csv"] {
            let p = run.join(f);
            if p.is_file() {
                let name = format!("{}/{f}", run.file_name().unwrap().to_string_lossy());
                v.push((name, std::fs::read(&p).expect("read")));
            }
        }
    }
    v.sort();
    v
}

/// The flags of a run on rig `rig` (a name or a file) in the iceoryx2 space `space`.
fn on_rig(rig: &str, space: &IoxSpace) -> Vec<String> {
    let mut f = s(&["--rig", rig]);
    f.extend(space.space_flags());
    f
}

const SMALL: &str = r#"
name = "small"
[runs]
theta_deg = [40, 45]
seeds = [1, 2]
loops = 1
[stop]
time_limit_s = 200
"#;

#[test]
fn a_campaign_on_local_processes_equals_one_process_in_every_layout() {
    let dir = tempfile::tempdir().expect("dir");
    let sc = write_file(dir.path(), "small.toml", SMALL);
    let one = dir.path().join("one");
    succeeded(campaign(&sc, &one, &[]));
    let reference = outputs(&one);
    assert_eq!(reference.len(), 16, "4 runs x 4 files");
    // The two processes over zenoh on loopback too: the runner hosts the PC's process on
    // its router session and steps one hop a step (`Clock::run_lockstep_hosting`).
    let shipped = std::fs::read_to_string(repo_path("hil-rigs/rigs/local-processes.toml"))
        .expect("local-processes.toml");
    let zenoh_rig = write_file(
        dir.path(),
        "local-zenoh.toml",
        &format!(
            "{}\n[zenoh]\ntopology = \"router\"\nendpoint = \"tcp/127.0.0.1:{}\"\n",
            shipped
                .replace("name = \"local-processes\"", "name = \"local-zenoh\"")
                .replace("transport = \"iceoryx2\"", "transport = \"zenoh\""),
            free_port()
        ),
    );
    let zenoh_rig = zenoh_rig.display().to_string();
    for rig in [
        "local-processes",
        "local-processes-per-service",
        zenoh_rig.as_str(),
    ] {
        let space = IoxSpace::new(&format!("sc{}", rig.len()));
        let d = dir.path().join(format!("rig{}", rig.len()));
        let out = campaign(&sc, &d, &on_rig(rig, &space));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{rig}: {err}");
        let name = Path::new(rig)
            .file_stem()
            .map_or(rig.into(), |n| n.to_string_lossy());
        assert!(err.contains(&format!("on rig '{name}'")), "{err}");
        let got = outputs(&d);
        assert_eq!(got.len(), reference.len(), "{rig}");
        for ((name, a), (name2, b)) in reference.iter().zip(&got) {
            assert_eq!(name, name2);
            assert!(a == b, "{rig}: {name} differs from one process");
        }
        assert!(d.join("summary.json").is_file() && d.join("runs/theta40_s1/run.mcap").is_file());
        // The recording too: every data topic holds the messages of one process, whether
        // a process kept the topic to itself or it crossed to another.
        let read = |dir: &Path| {
            sailbench_recorder::read_file(&dir.join("runs/theta40_s1/run.mcap")).expect("mcap")
        };
        let (a, b) = (read(&one), read(&d));
        for t in TOPICS.iter().filter(|t| !t.name.starts_with("sys/")) {
            let (ma, mb) = (messages(&a, t.name), messages(&b, t.name));
            assert!(
                !ma.is_empty() || t.name == "run/event" || t.name == "boat/event",
                "{rig}: {} empty",
                t.name
            );
            assert!(
                ma == mb,
                "{rig}: the recording's {} differs from one process",
                t.name
            );
        }
    }
}

const FAULTS: &str = r#"
name = "faults"
[runs]
theta_deg = [40]
seeds = [1]
loops = 1
[stop]
time_limit_s = 70
[[faults]]
kind = "kill_service"
service = "sail"
at_s = 60.0
[[faults]]
kind = "message_drop"
topic = "sensors/compass"
rate = 0.5
from_s = 5.0
until_s = 30.0
[[faults]]
kind = "camera_blackout"
from_s = 30.0
until_s = 35.0
[[faults]]
kind = "gust"
start_s = 40.0
duration_s = 5.0
speed_delta_m_s = 1.0
[[faults]]
kind = "compass_bias_step"
at_s = 50.0
bias_deg = 20.0
"#;

/// The messages of `topic` in a recording as JSON values, with their sim time in s.
fn messages(rec: &sailbench_recorder::Recording, topic: &str) -> Vec<(f64, serde_json::Value)> {
    rec.topic_messages(topic)
        .map(|m| {
            (m.log_time as f64 * 1e-9, {
                let c = &rec.channels[&m.channel_id];
                sailbench_recorder::payload_json(topic, &c.message_encoding, &m.data)
                    .expect("a message of the topic")
            })
        })
        .collect()
}

fn wrap(d: f64) -> f64 {
    (d + 540.0).rem_euclid(360.0) - 180.0
}

/// Each fault's effect, read from a run's recording and record.
fn assert_fault_effects(dir: &Path, label: &str) {
    let run = dir.join("runs/theta40_s1");
    let rec = sailbench_recorder::read_file(&run.join("run.mcap")).expect("recording");
    // kill_service: no sail command after 60 s, some before; the record names the fault.
    let sail = messages(&rec, "sail/cmd");
    assert!(
        sail.iter().any(|(t, _)| *t < 60.0),
        "{label}: no sail command at all"
    );
    assert!(
        sail.iter().all(|(t, _)| *t < 60.0 + 1e-9),
        "{label}: sail commanded after its kill"
    );
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("record.json")).expect("record"))
            .expect("json");
    let faults = record["faults"].to_string();
    assert!(faults.contains("sail killed at 60 s"), "{label}: {record}");
    let summary = std::fs::read_to_string(dir.join("summary.json")).expect("summary");
    assert!(
        summary.contains("sail killed at 60 s"),
        "{label}: {summary}"
    );
    // camera_blackout: no valid fix inside the window, valid ones around it.
    let fixes = messages(&rec, "star/fix");
    let valid = |from: f64, until: f64| {
        fixes
            .iter()
            .filter(|(t, m)| *t >= from && *t < until && m["valid"] == true)
            .count()
    };
    assert_eq!(valid(30.0, 35.0), 0, "{label}: a fix in the blackout");
    assert!(
        valid(25.0, 30.0) > 10 && valid(35.0, 40.0) > 10,
        "{label}: no fixes around the blackout"
    );
    // gust: the wind at the boat rises by about the gust's 1 m/s at its middle.
    let wind = messages(&rec, "env/wind");
    let speed = |from: f64, until: f64| {
        let v: Vec<f64> = wind
            .iter()
            .filter(|(t, _)| *t >= from && *t < until)
            .map(|(_, m)| m["speed_m_s"].as_f64().expect("speed"))
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let rise = speed(42.0, 43.0) - speed(36.0, 39.0);
    assert!(
        rise > 0.6,
        "{label}: the gust raised the wind by {rise:.2} m/s only"
    );
    // compass_bias_step: compass minus true heading jumps by about 20 degrees at 50 s.
    let pose = messages(&rec, "env/pose");
    let compass = messages(&rec, "sensors/compass");
    let err = |from: f64, until: f64| {
        let v: Vec<f64> = compass
            .iter()
            .filter(|(t, _)| *t >= from && *t < until)
            .filter_map(|(t, c)| {
                let p = pose.iter().find(|(tp, _)| (tp - t).abs() < 1e-6)?;
                Some(wrap(
                    c["heading_deg"].as_f64()? - p.1["heading_deg"].as_f64()?,
                ))
            })
            .collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let step = err(51.0, 58.0) - err(42.0, 49.0);
    assert!(
        (step - 20.0).abs() < 4.0,
        "{label}: the heading error stepped by {step:.1} degrees"
    );
}

#[test]
fn every_fault_kind_acts_on_one_process_and_on_a_process_rig_alike() {
    let dir = tempfile::tempdir().expect("dir");
    let sc = write_file(dir.path(), "faults.toml", FAULTS);
    let one = dir.path().join("one");
    let out = campaign(&sc, &one, &[]);
    // The killed sail leaves the loop unfinished: the campaign names the fault.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("failed: theta40_s1: did not finish: sail killed at 60 s"),
        "{err}"
    );
    assert_fault_effects(&one, "one process");

    let space = IoxSpace::new("scfault");
    let per = dir.path().join("per");
    let out = campaign(&sc, &per, &on_rig("local-processes-per-service", &space));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("sail killed at 60 s"), "{err}");
    assert_fault_effects(&per, "process rig");
    // message_drop: the loss changes the run, and acts the same over iceoryx2 as in one
    // process (each subscriber's loss is seeded by its topic and node).
    assert_eq!(
        outputs(&one),
        outputs(&per),
        "the faulted run differs between the rigs"
    );
    let clean = write_file(
        dir.path(),
        "drop-only.toml",
        &FAULTS[..FAULTS
            .find("[[faults]]\nkind = \"camera_blackout\"")
            .expect("cut")]
            .replace("at_s = 60.0", "at_s = 69.0")
            .replace("rate = 0.5", "rate = 0.0"),
    );
    let lossy = write_file(
        dir.path(),
        "drop.toml",
        &FAULTS[..FAULTS
            .find("[[faults]]\nkind = \"camera_blackout\"")
            .expect("cut")]
            .replace("at_s = 60.0", "at_s = 69.0"),
    );
    let (a, b) = (dir.path().join("clean"), dir.path().join("lossy"));
    campaign(&clean, &a, &[]);
    campaign(&lossy, &b, &[]);
    let heading = |d: &Path| std::fs::read(d.join("runs/theta40_s1/series.csv")).expect("series");
    assert_ne!(
        heading(&a),
        heading(&b),
        "dropping half the compass readings changed nothing"
    );
}

#[test]
fn faults_that_cannot_act_on_a_rig_and_bad_rigs_are_refused_by_name() {
    let dir = tempfile::tempdir().expect("dir");
    let check = |text: &str, rig: Option<&str>| {
        let p = write_file(dir.path(), "s.toml", text);
        let mut args = s(&["scenario", "check", &p.display().to_string()]);
        if let Some(r) = rig {
            args.extend(s(&["--rig", r]));
        }
        run_fails(&args, Duration::from_secs(60))
    };
    let base = "name = \"t\"\n[runs]\ntheta_deg = [40]\n";
    let bias =
        format!("{base}[[faults]]\nkind = \"compass_bias_step\"\nat_s = 1.0\nbias_deg = 5.0\n");
    let blackout =
        format!("{base}[[faults]]\nkind = \"camera_blackout\"\nfrom_s = 1.0\nuntil_s = 2.0\n");
    let kill =
        format!("{base}[[faults]]\nkind = \"kill_service\"\nservice = \"compass\"\nat_s = 1.0\n");
    let moon = format!("rig = \"moon\"\n{base}");
    let cases: [(&str, Option<&str>, &[&str]); 7] = [
        (
            &bias,
            Some("pi-hil"),
            &[
                "s.toml",
                "faults[0].kind",
                "compass_bias_step",
                "pi-hil",
                "real BNO055",
            ],
        ),
        (&bias, Some("hal-emulated"), &["no compass emulator"]),
        (
            &blackout,
            Some("camera-real"),
            &["faults[0].kind", "real STAr PC"],
        ),
        (
            &kill,
            Some("local-processes"),
            &["faults[0].service", "\"compass\"", "shares process 'boat'"],
        ),
        (
            &kill,
            Some("hal-emulated"),
            &[
                "faults[0].service",
                "one of the services of rig 'hal-emulated'",
            ],
        ),
        (&moon, None, &["`rig`", "\"moon\"", "unknown rig"]),
        (base, Some("moon"), &["`--rig`", "moon"]),
    ];
    for (text, rig, names) in cases {
        assert_names(&check(text, rig), names);
    }
    let thin = write_file(
        dir.path(),
        "thin.toml",
        "name = \"thin\"\n[services.physics]\nside = \"pc\"\ntransport = \"in-process\"\n[services.report]\nside = \"pc\"\ntransport = \"in-process\"\n",
    );
    let e = check(base, Some(&thin.display().to_string()));
    assert!(e.contains("`--rig`") || e.contains("`rig`"), "{e}");
    assert!(
        e.contains("lacks") && e.contains("course") && e.contains("thin.toml"),
        "{e}"
    );
    // And they are fine where they can act.
    let p = write_file(dir.path(), "ok.toml", &bias);
    let mut args = s(&["scenario", "check", &p.display().to_string()]);
    args.extend(s(&["--rig", "local-processes"]));
    run_ok(&args, Duration::from_secs(60));
}

#[test]
fn a_real_time_rig_campaign_of_one_short_run_writes_every_output() {
    let dir = tempfile::tempdir().expect("dir");
    let mut rig =
        String::from("name = \"rt-short\"\nclock = \"realtime\"\nbus_rig = \"rtshort\"\n");
    for n in BENCH_SERVICES {
        let process = if matches!(n, "actuators" | "compass" | "power-module") {
            "boat"
        } else {
            "pc"
        };
        rig.push_str(&format!(
            "[services.{n}]\nside = \"pc\"\ntransport = \"iceoryx2\"\nprocess = \"{process}\"\n"
        ));
    }
    let rig = write_file(dir.path(), "rt-short.toml", &rig);
    let sc = write_file(
        dir.path(),
        "short.toml",
        "name = \"short\"\n[runs]\ntheta_deg = [40]\nloops = 1\n[stop]\ntime_limit_s = 3\n",
    );
    let space = IoxSpace::new("scrt");
    let out_dir = dir.path().join("out");
    let out = campaign(&sc, &out_dir, &on_rig(&rig.display().to_string(), &space));
    // Three seconds cannot finish a loop: the run is reported as unfinished, with outputs.
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("did not finish") && err.contains("on rig 'rt-short'"),
        "{err}"
    );
    let run = out_dir.join("runs/theta40_s1");
    for f in [
        "record.json",
        "loops.csv",
        "tacks.csv",
        "series.csv",
        "run.mcap",
    ] {
        assert!(run.join(f).is_file(), "{f} missing: {err}");
    }
    for f in [
        "results.csv",
        "results.json",
        "summary.json",
        "campaign.json",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let record: serde_json::Value =
        serde_json::from_slice(&std::fs::read(run.join("record.json")).expect("record"))
            .expect("json");
    let sim = record["sim_s"].as_f64().expect("sim_s");
    assert!((2.9..=3.1).contains(&sim), "{record}");
}

/// `optimize` sails its runs through the campaign's run entry point: on a process rig it
/// asks for, and gets, what it gets in one process.
#[test]
fn optimize_on_a_process_rig_searches_as_in_one_process() {
    let (dir, sc) = temp_file(
        "search.toml",
        "name = \"search\"\n[runs]\ntheta_deg = [38, 42]\nseeds = [1, 2]\nloops = 1\n\
         [stop]\ntime_limit_s = 200\n[outputs]\nseries = false\nrecord = false\n",
    );
    let search = |out: &Path, extra: &[String]| {
        let mut args = s(&["optimize", &sc.display().to_string(), "--out"]);
        args.push(out.display().to_string());
        args.extend(s(&["--max-runs", "6"]));
        args.extend_from_slice(extra);
        let o = run_ok(&args, CAMPAIGN_T);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        let json: serde_json::Value = serde_json::from_slice(
            &std::fs::read(out.join("optimize.json")).expect("optimize.json"),
        )
        .expect("json");
        (json, err)
    };
    let (one, _) = search(&dir.path().join("one"), &[]);
    let space = IoxSpace::new("opt");
    let (procs, err) = search(
        &dir.path().join("procs"),
        &on_rig("local-processes", &space),
    );
    assert_eq!(procs["rig"], "local-processes", "{err}");
    assert_eq!(one["rig"], "emulated");
    assert_eq!(procs["outcome"]["runs"], 6);
    assert_eq!(one["outcome"], procs["outcome"]);
}
