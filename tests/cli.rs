//! The operator command: help on every subcommand, clear errors on bad input, the live views.

use crate::common;

use std::time::Duration;

use common::*;

#[test]
fn every_subcommand_has_help() {
    for sub in [
        "demo", "node", "clock", "bridge", "nodes", "topics", "echo", "schema", "bench", "polar",
    ] {
        let out = run(&s(&[sub, "--help"]), Duration::from_secs(20));
        assert!(out.status.success(), "{sub} --help failed");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{sub}"
        );
    }
}

#[test]
fn unknown_topic_and_backend_are_named_in_the_error() {
    for (args, names) in [
        (&["echo", "no/such"][..], &["no/such", "rudder/cmd"]),
        (
            &["nodes", "--backend", "carrier-pigeon"],
            &["carrier-pigeon", "iceoryx2"],
        ),
    ] {
        run_refused(&s(args), Duration::from_secs(20), names);
    }
}

#[test]
fn bad_bus_config_file_names_file_and_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (text, names) in [
        (
            "backend = \"iceoryx2\"\nrig = \"lab\"\nspeed = 3\n",
            &["bus.toml", "speed"],
        ),
        ("rig = \"bad rig!\"\n", &["rig", "bad rig!"]),
    ] {
        let path = write_file(dir.path(), "bus.toml", text);
        run_refused(
            &s(&["nodes", "--bus-config", &path.display().to_string()]),
            Duration::from_secs(20),
            names,
        );
    }
}

#[test]
fn nodes_and_topics_show_a_running_bridge() {
    let space = IoxSpace::new("live");
    let (_bridge, _port) = spawn_listening(
        |port| {
            let listen = format!("tcp/127.0.0.1:{port}");
            let mut args = s(&["bridge", "--duration-s", "30", "--name", "bridge-live"]);
            args.extend(s(&["--listen", &listen]));
            args.extend(space.flags("live"));
            sailbench(&args)
        },
        Duration::from_secs(20),
    );

    let mut nodes = s(&["nodes", "--json", "--window-s", "2.5"]);
    nodes.extend(space.flags("live"));
    let listed = wait_for(Duration::from_secs(20), || {
        let out = run_ok(&nodes, Duration::from_secs(20));
        let rows: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        rows.as_array()?
            .iter()
            .find(|r| r["name"] == "bridge-live")
            .cloned()
    })
    .expect("bridge-live listed by nodes");
    assert!(listed["last_seen_ms"].as_u64().expect("age") < 2500);
    assert!(listed["subscribes"]
        .as_array()
        .expect("list")
        .iter()
        .any(|t| t == "rudder/cmd"));

    let mut topics = s(&["topics", "--json", "--window-s", "2.5"]);
    topics.extend(space.flags("live"));
    let out = run(&topics, Duration::from_secs(20));
    assert!(out.status.success());
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let row = |topic: &str| {
        rows.as_array()
            .expect("rows")
            .iter()
            .find(|r| r["topic"] == topic)
            .unwrap_or_else(|| panic!("no {topic} row: {rows}"))
            .clone()
    };
    let hb = row("sys/heartbeat");
    assert!(hb["publishers"].as_u64().expect("pubs") >= 1);
    assert!(hb["rate_hz"].as_f64().expect("rate") > 0.0, "{hb}");
    let cmd = row("rudder/cmd");
    assert!(cmd["subscribers"].as_u64().expect("subs") >= 1, "{cmd}");
}

#[test]
fn wire_format_doc_is_current() {
    let out = run(&s(&["schema", "--markdown"]), Duration::from_secs(20));
    assert!(out.status.success());
    let doc =
        std::fs::read_to_string(repo_path("docs/wire-format.md")).expect("docs/wire-format.md");
    assert!(
        doc == String::from_utf8_lossy(&out.stdout),
        "docs/wire-format.md is stale: run `sailbench schema --markdown > docs/wire-format.md`"
    );
}

#[test]
fn parameters_doc_is_current_and_names_every_parameter_file() {
    let out = run_ok(&s(&["params", "doc"]), Duration::from_secs(20));
    let generated = String::from_utf8_lossy(&out.stdout);
    let doc = std::fs::read_to_string(repo_path("docs/parameters.md")).expect("docs/parameters.md");
    assert!(
        doc == generated,
        "docs/parameters.md is stale: run `sailbench params doc > docs/parameters.md`"
    );
    // The binary documents the files it was built with; every file on disk is among them.
    for service in std::fs::read_dir(repo_path("services")).expect("services") {
        let dir = service.expect("entry").path().join("params");
        for f in std::fs::read_dir(&dir).into_iter().flatten() {
            let path = f.expect("entry").path();
            if path.extension().is_some_and(|e| e == "toml") {
                let rel = path
                    .strip_prefix(repo_path("."))
                    .unwrap_or(&path)
                    .display()
                    .to_string();
                let rel = rel.trim_start_matches("./");
                assert!(
                    doc.contains(&format!("## `{rel}`")),
                    "{rel} missing from docs/parameters.md"
                );
            }
        }
    }
}

#[test]
fn every_shipped_bus_config_parses() {
    let files = shipped_toml_files("hil-rigs/bus");
    for path in &files {
        let text = read_text(path);
        let cfg: sailbench_bus::BusConfig =
            toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        cfg.validate()
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        // Shipped files never point beyond loopback.
        for ep in cfg.zenoh.listen.iter().chain(&cfg.zenoh.connect) {
            assert!(ep.contains("127.0.0.1") || ep.contains("[::1]"), "{ep}");
        }
    }
    assert!(files.len() >= 3);
}

#[test]
fn shipped_force_map_is_what_the_generator_writes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("map.csv");
    run_ok(
        &s(&["forcemap", "--out", &out.display().to_string()]),
        Duration::from_secs(60),
    );
    let fresh = std::fs::read_to_string(&out).expect("generated map");
    let shipped =
        std::fs::read_to_string(repo_path("hil-rigs/maps/forward-force.csv")).expect("shipped map");
    assert!(
        fresh == shipped,
        "hil-rigs/maps/forward-force.csv is stale: run `sailbench forcemap`"
    );
}

#[test]
fn sail_runs_the_course_fully_emulated() {
    let args = s(&[
        "sail",
        "--theta",
        "40",
        "--loops",
        "2",
        "--seeds",
        "4",
        "--json",
        "--controller",
        &repo_path("services/control/params/controller.toml")
            .display()
            .to_string(),
        "--force-map",
        &repo_path("hil-rigs/maps/forward-force.csv")
            .display()
            .to_string(),
    ]);
    let out = run_ok(&args, Duration::from_secs(120));
    let run: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON line");
    assert_eq!(run["finished"], true, "{run}");
    assert_eq!(run["left_pool"], 0, "{run}");
    let loops = run["loops"].as_array().expect("loops");
    assert_eq!(loops.len(), 2);
    for l in loops {
        let t = l["time_s"].as_f64().expect("time");
        assert!((40.0..90.0).contains(&t), "{l}");
        assert!(l["energy_j"].as_f64().expect("energy") > 100.0, "{l}");
        assert!(l["tacks"].as_u64().expect("tacks") >= 2, "{l}");
    }
}

#[test]
fn a_missing_parameter_file_is_named_once_with_its_cause() {
    let err = run_refused(
        &s(&[
            "sail",
            "--controller",
            "/nonexistent/controller.toml",
            "--json",
        ]),
        Duration::from_secs(20),
        &["/nonexistent/controller.toml", "cannot read"],
    );
    assert_eq!(
        err.matches("No such file or directory").count(),
        1,
        "the cause is repeated: {err}"
    );
}

#[test]
fn polar_prints_the_best_vmg_and_names_a_bad_theta() {
    let scenario = repo_path("scenarios/paper-theta-sweep.toml")
        .display()
        .to_string();
    let legs = |theta: &str| {
        s(&[
            "polar",
            &scenario,
            "--theta",
            theta,
            "--seeds",
            "1",
            "--settle-s",
            "10",
            "--measure-s",
            "20",
        ])
    };
    let out = run_ok(&legs("45,90"), Duration::from_secs(60));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("| 45.0 |") && text.contains("| 90.0 |"),
        "{text}"
    );
    assert!(
        text.contains("best VMG:") && text.contains("at theta 45.0 deg"),
        "{text}"
    );

    run_refused(
        &legs("45,200"),
        Duration::from_secs(60),
        &["theta 200 deg", "(0, 180)"],
    );
}
