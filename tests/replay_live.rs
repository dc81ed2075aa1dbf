//! A recording replayed across processes into a service under test, and the live view.

mod common;

use std::net::TcpStream;
use std::time::Duration;

use common::*;
use sailbench_recorder::read_file;
use serde_json::{json, Value};

#[test]
fn lockstep_replay_drives_a_rudder_process_to_the_recorded_commands() {
    let dir = tempfile::tempdir().unwrap();
    let original = dir.path().join("original.mcap");
    sail_recording("10", &original);

    let space = IoxSpace::new("replay");
    let flags = space.flags("replay");
    let replayed = dir.path().join("replayed.mcap");
    let with = |mut args: Vec<String>| {
        args.extend(flags.clone());
        let mut c = sailbench(&args);
        c.current_dir(repo_path("."));
        Guard::spawn(c)
    };
    let clock = with(s(&[
        "clock",
        "--participants",
        "3",
        "--steps",
        "500",
        "--dt-ms",
        "20",
    ]));
    let replay = with(s(&[
        "replay",
        original.to_str().unwrap(),
        "--lockstep",
        "--topic",
        "sensors/compass",
        "--topic",
        "nav/state",
    ]));
    let rudder = with(s(&["node", "rudder"]));
    let recorder = with(s(&[
        "node",
        "recorder",
        "--mcap",
        replayed.to_str().unwrap(),
    ]));
    for (name, g) in [
        ("clock", clock),
        ("replay", replay),
        ("rudder", rudder),
        ("recorder", recorder),
    ] {
        let out = g.wait_output(Duration::from_secs(120));
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let a = read_file(&original).unwrap();
    let b = read_file(&replayed).unwrap();
    assert!(b.complete);
    let cmds = |r: &sailbench_recorder::Recording| -> Vec<Vec<u8>> {
        r.topic_messages("rudder/cmd")
            .map(|m| m.data.clone())
            .collect()
    };
    let (ca, cb) = (cmds(&a), cmds(&b));
    assert!(ca.len() > 400, "{}", ca.len());
    assert_eq!(ca.len(), cb.len());
    assert!(
        ca == cb,
        "the rudder process did not reproduce the recorded commands"
    );
    // Only the chosen topics were replayed.
    assert_eq!(b.topic_messages("env/pose").count(), 0);
    assert_eq!(
        b.topic_messages("sensors/compass").count(),
        a.topic_messages("sensors/compass").count()
    );
}

fn connect(port: u16) -> Option<tungstenite::WebSocket<TcpStream>> {
    use tungstenite::client::IntoClientRequest;
    let stream = TcpStream::connect(("127.0.0.1", port)).ok()?;
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .ok()?;
    let mut req = format!("ws://127.0.0.1:{port}")
        .into_client_request()
        .ok()?;
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().ok()?);
    tungstenite::client(req, stream).ok().map(|(ws, _)| ws)
}

#[test]
fn live_view_streams_the_run_over_the_foxglove_protocol() {
    let port = free_port();
    let addr = format!("127.0.0.1:{port}");
    let cmd = sail_cmd("60", &["--live", &addr, "--live-speed", "4"]);
    let _run = Guard::spawn(cmd);
    let mut ws = wait_for(Duration::from_secs(30), || connect(port)).expect("connect");
    let mut channels: std::collections::BTreeMap<String, u64> = Default::default();
    let mut server_info = false;
    while !(server_info && channels.contains_key("env/pose") && channels.contains_key("/pool")) {
        if let tungstenite::Message::Text(t) = ws.read().expect("server message") {
            let v: Value = serde_json::from_str(&t).unwrap();
            match v["op"].as_str() {
                Some("serverInfo") => server_info = true,
                Some("advertise") => {
                    for c in v["channels"].as_array().unwrap() {
                        channels.insert(
                            c["topic"].as_str().unwrap().into(),
                            c["id"].as_u64().unwrap(),
                        );
                    }
                }
                _ => {}
            }
        }
    }
    for t in [
        "rudder/cmd",
        "sail/cmd",
        "motor/cmd",
        "power/sample",
        "power/energy",
        "sensors/compass",
        "/tf",
        "/trajectory",
    ] {
        assert!(channels.contains_key(t), "no channel {t}: {channels:?}");
    }
    let sub = json!({"op": "subscribe", "subscriptions": [
        {"id": 1, "channelId": channels["env/pose"]},
        {"id": 2, "channelId": channels["/pool"]},
    ]});
    ws.send(tungstenite::Message::Text(sub.to_string().into()))
        .unwrap();
    let mut poses = Vec::new();
    let mut pool = false;
    while poses.len() < 20 || !pool {
        let msg = ws
            .read()
            .unwrap_or_else(|e| panic!("after {} poses (pool seen: {pool}): {e}", poses.len()));
        if let tungstenite::Message::Binary(b) = msg {
            assert_eq!(b[0], 0x01, "message data opcode");
            let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
            let t = u64::from_le_bytes(b[5..13].try_into().unwrap());
            match sub {
                1 => {
                    let v: Value = serde_json::from_slice(&b[13..]).expect("pose is JSON");
                    assert_eq!(v["header"]["time_ns"].as_u64(), Some(t));
                    assert!(v["x_m"].as_f64().is_some_and(|x| (0.0..=8.0).contains(&x)));
                    poses.push(t);
                }
                2 => pool = true,
                other => panic!("subscription {other}"),
            }
        }
    }
    // Sim time goes forward message by message.
    assert!(poses.windows(2).all(|w| w[0] < w[1]), "{poses:?}");
}

#[test]
fn the_foxglove_layout_plots_fields_the_bench_streams() {
    let text =
        std::fs::read_to_string(repo_path("hil-rigs/foxglove/sailbench-layout.json")).unwrap();
    let layout: Value = serde_json::from_str(&text).expect("layout is JSON");
    let panels = layout["configById"].as_object().unwrap();
    assert!(panels.contains_key("3D!pool"));
    let topics = panels["3D!pool"]["topics"].as_object().unwrap();
    for t in ["/pool", "/trajectory", "/tf"] {
        assert!(topics.contains_key(t), "3D panel misses {t}");
    }
    let mut paths = 0;
    for (id, p) in panels.iter().filter(|(id, _)| id.starts_with("Plot!")) {
        for path in p["paths"].as_array().unwrap() {
            // `"topic/name".field`
            let v = path["value"].as_str().unwrap();
            let (topic, field) = v
                .strip_prefix('"')
                .and_then(|r| r.split_once("\"."))
                .unwrap_or_else(|| panic!("{id}: {v}"));
            let info = sailbench_bus_schema::topic_by_name(topic)
                .unwrap_or_else(|| panic!("{id}: no topic {topic}"));
            assert!(
                sailbench_recorder::live::LIVE_TOPICS.contains(&info.index),
                "{id}: {topic} is not streamed live"
            );
            assert!(
                info.fields.iter().any(|f| f.name == field),
                "{id}: {topic} has no {field}"
            );
            paths += 1;
        }
    }
    assert!(paths >= 10);
}

#[test]
fn free_running_replay_publishes_the_recorded_messages_with_their_headers() {
    use sailbench_bus::{Bus, Node};
    let dir = tempfile::tempdir().unwrap();
    let original = dir.path().join("original.mcap");
    sail_recording("4", &original);
    let space = IoxSpace::new("rtreplay");
    let bus = Bus::open(&space.config("rtreplay"), "probe").unwrap();
    let node = Node::new(&bus, "probe").unwrap();
    let mut compass = node.subscriber(sailbench_bus_schema::COMPASS).unwrap();
    let mut args = s(&[
        "replay",
        original.to_str().unwrap(),
        "--speed",
        "8",
        "--topic",
        "sensors/compass",
    ]);
    args.extend(space.flags("rtreplay"));
    let mut replay = Guard::spawn(sailbench(&args));
    let mut got = Vec::new();
    let done = wait_for(Duration::from_secs(60), || {
        while let Some(m) = compass.try_recv().unwrap() {
            got.push(m);
        }
        replay.0.as_mut().unwrap().try_wait().unwrap().map(|_| ())
    });
    assert!(done.is_some(), "replay did not finish");
    while let Some(m) = compass.try_recv().unwrap() {
        got.push(m);
    }
    let out = replay.wait_output(Duration::from_secs(10));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let rec = read_file(&original).unwrap();
    let want: Vec<Vec<u8>> = rec
        .topic_messages("sensors/compass")
        .map(|m| m.data.clone())
        .collect();
    assert!(
        err.contains(&format!("replayed {n} of {n} messages", n = want.len())),
        "{err}"
    );
    let seen: Vec<Vec<u8>> = got.iter().map(|m| serde_json::to_vec(m).unwrap()).collect();
    assert_eq!(seen.len(), want.len());
    assert!(seen == want, "replayed messages differ from the recording");
}

#[test]
fn recording_subcommands_have_help_and_refuse_bad_flags() {
    for sub in [
        &["log", "--help"][..],
        &["log", "check", "--help"],
        &["log", "export", "--help"],
        &["replay", "--help"],
    ] {
        let out = run(&s(sub), Duration::from_secs(20));
        assert!(
            out.status.success() && String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{sub:?}"
        );
    }
    let out = run(&s(&["replay", "x.mcap"]), Duration::from_secs(20));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("in-process"), "{err}");
    let out = run(
        &s(&["sail", "--live", "nonsense", "--time-limit-s", "1"]),
        Duration::from_secs(20),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("nonsense"), "{err}");
}
