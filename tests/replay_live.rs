//! A recording replayed across processes into a service under test, and the live view.

use crate::common;

use std::net::TcpStream;
use std::time::Duration;

use common::*;
use sailbench_recorder::read_file;
use serde_json::{json, Value};

/// A temporary directory holding `original.mcap`, a `sail` run of `limit_s` recorded.
fn recorded(limit_s: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let original = dir.path().join("original.mcap");
    sail_recording(limit_s, &original);
    (dir, original)
}

#[test]
fn lockstep_replay_drives_a_rudder_process_to_the_recorded_commands() {
    let (dir, original) = recorded("10");

    let space = IoxSpace::new("replay");
    let flags = space.flags("replay");
    let replayed = dir.path().join("replayed.mcap");
    let with = |mut args: Vec<String>| {
        args.extend(flags.clone());
        Guard::spawn(sailbench(&args))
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
    // The recorder's process notes its wall-clock start; the original's command did too.
    assert!(b.wall_clock_start_unix_ns().is_some(), "{:?}", b.metadata);
    assert!(a.wall_clock_start_unix_ns().is_some(), "{:?}", a.metadata);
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

/// Starts `sail --live 127.0.0.1:0` for `limit_s` s of sim time at `speed` x real time and
/// learns the port the server got from what the program prints.
fn live_run(limit_s: &str, speed: &str) -> (Guard, u16) {
    let (run, port, _) = live_run_logged(limit_s, speed);
    (run, port)
}

/// [`live_run`], and the lines of the run's error output after the one naming the address.
pub(crate) fn live_run_logged(
    limit_s: &str,
    speed: &str,
) -> (Guard, u16, std::sync::mpsc::Receiver<String>) {
    use std::io::BufRead;
    let cmd = sail_cmd(limit_s, &["--live", "127.0.0.1:0", "--live-speed", speed]);
    let mut run = Guard::spawn(cmd);
    let err = run.0.as_mut().unwrap().stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    // Drains the run's error output to its end, so the run never blocks on a full pipe.
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    let mut seen = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        let Ok(line) = rx.recv_timeout(left) else {
            panic!("no live view address printed within 60 s; stderr: {seen:?}");
        };
        if let Some(rest) = line.split("ws://127.0.0.1:").nth(1) {
            let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
            let port: u16 = digits
                .parse()
                .unwrap_or_else(|_| panic!("port in {line:?}"));
            assert_ne!(port, 0, "{line}");
            return (run, port, rx);
        }
        seen.push(line);
    }
}

pub(crate) type Ws = tungstenite::WebSocket<TcpStream>;

/// A WebSocket handshake offering only `protocol`; the socket and the subprotocol the server
/// chose.
pub(crate) fn handshake(
    port: u16,
    protocol: &str,
) -> Result<(Ws, Option<String>), tungstenite::Error> {
    use tungstenite::client::IntoClientRequest;
    let stream = TcpStream::connect(("127.0.0.1", port)).map_err(tungstenite::Error::Io)?;
    stream
        .set_read_timeout(Some(Duration::from_secs(10)))
        .map_err(tungstenite::Error::Io)?;
    let mut req = format!("ws://127.0.0.1:{port}").into_client_request()?;
    req.headers_mut()
        .insert("Sec-WebSocket-Protocol", protocol.parse().unwrap());
    let (ws, res) = tungstenite::client(req, stream).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => e,
        tungstenite::HandshakeError::Interrupted(_) => {
            tungstenite::Error::Io(std::io::ErrorKind::WouldBlock.into())
        }
    })?;
    let chosen = res
        .headers()
        .get("Sec-WebSocket-Protocol")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    Ok((ws, chosen))
}

fn connect(port: u16) -> Option<Ws> {
    handshake(port, "foxglove.sdk.v1").ok().map(|(ws, _)| ws)
}

/// The next text message of `ws`, as JSON.
pub(crate) fn next_json(ws: &mut Ws) -> Value {
    loop {
        if let tungstenite::Message::Text(t) = ws.read().expect("server message") {
            return serde_json::from_str(&t).expect("JSON");
        }
    }
}

#[test]
fn the_live_view_answers_each_subprotocol_offered_alone_with_that_subprotocol() {
    let (_run, port) = live_run("120", "1");
    for protocol in [
        "foxglove.sdk.v1",
        "foxglove.websocket.v1",
        "foxglove.sdk.v1.1",
    ] {
        let (mut ws, chosen) = wait_for(Duration::from_secs(30), || handshake(port, protocol).ok())
            .unwrap_or_else(|| panic!("{protocol}: handshake refused"));
        assert_eq!(chosen.as_deref(), Some(protocol));
        let info = next_json(&mut ws);
        assert_eq!(info["op"], "serverInfo", "{protocol}: {info}");
        let caps = info["capabilities"].as_array().expect("capabilities");
        assert!(caps.iter().any(|c| c == "time"), "{protocol}: {info}");
        let adv = next_json(&mut ws);
        assert_eq!(adv["op"], "advertise", "{protocol}: {adv}");
        drop(ws.close(None));
    }
    // A name neither server speaks is refused, as the SDK refuses it.
    match handshake(port, "foxglove.websocket.v2") {
        Err(tungstenite::Error::Http(res)) => assert_eq!(res.status(), 400),
        Err(e) => panic!("unexpected error {e}"),
        Ok((_, p)) => panic!("an unknown subprotocol was accepted as {p:?}"),
    }
}

/// `npm ci` in tests/foxglove-client (`.ci/setup` runs it) installs the client.
const NODE_CLIENT: &str = "tests/foxglove-client";

#[test]
fn the_official_foxglove_ws_protocol_client_reads_the_live_view() {
    let dir = repo_path(NODE_CLIENT);
    let pkg = dir.join("node_modules/@foxglove/ws-protocol/package.json");
    let text = std::fs::read_to_string(&pkg).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; install the client with `npm ci` in {NODE_CLIENT} (.ci/setup does)",
            pkg.display()
        )
    });
    let version = serde_json::from_str::<Value>(&text).unwrap()["version"].clone();
    assert!(
        version.as_str().is_some_and(|v| v.starts_with("0.8.")),
        "@foxglove/ws-protocol {version}, expected 0.8.x"
    );
    let (_run, port) = live_run("120", "2");
    let mut node = std::process::Command::new("node");
    node.arg("check-live.js")
        .arg(format!("ws://127.0.0.1:{port}"))
        .current_dir(&dir)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let child = node
        .spawn()
        .unwrap_or_else(|e| panic!("cannot run node (Node.js 20 is needed): {e}"));
    let out = Guard(Some(child)).wait_output(Duration::from_secs(90));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "node client: {stderr}{stdout}");
    let seen: Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    assert_eq!(seen["protocol"], "foxglove.websocket.v1", "{seen}");
    let caps = seen["serverInfo"]["capabilities"].as_array().unwrap();
    assert!(caps.iter().any(|c| c == "time"), "{seen}");
    let channels = seen["channels"].as_array().unwrap();
    for t in ["env/pose", "rudder/cmd", "power/energy", "/tf", "/pool"] {
        assert!(channels.iter().any(|c| c == t), "no {t}: {seen}");
    }
    assert!(seen["poses"].as_u64() >= Some(20), "{seen}");
    assert!(seen["times"].as_u64() >= Some(20), "{seen}");
    let ns = |k: &str| seen[k].as_str().unwrap().parse::<u64>().unwrap();
    assert!(
        ns("lastTimeNs") > ns("firstTimeNs"),
        "sim time did not go on: {seen}"
    );
}

#[test]
fn live_view_streams_the_run_over_the_foxglove_protocol() {
    let (_run, port) = live_run("60", "4");
    let mut ws = wait_for(Duration::from_secs(30), || connect(port)).expect("connect");
    let mut channels: std::collections::BTreeMap<String, u64> = Default::default();
    let mut server_info = false;
    while !(server_info && channels.contains_key("env/pose") && channels.contains_key("/pool")) {
        if let tungstenite::Message::Text(t) = ws.read().expect("server message") {
            let v: Value = serde_json::from_str(&t).unwrap();
            match v["op"].as_str() {
                Some("serverInfo") => {
                    let caps = v["capabilities"].as_array().expect("capabilities");
                    assert!(caps.iter().any(|c| c == "time"), "{v}");
                    server_info = true;
                }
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
    let mut times = Vec::new();
    let mut pool = false;
    while poses.len() < 20 || times.len() < 20 || !pool {
        let msg = ws
            .read()
            .unwrap_or_else(|e| panic!("after {} poses (pool seen: {pool}): {e}", poses.len()));
        if let tungstenite::Message::Binary(b) = msg {
            if b[0] == 0x02 {
                // Time: the server's sim time, ns.
                assert_eq!(b.len(), 9, "time message");
                times.push(u64::from_le_bytes(b[1..9].try_into().unwrap()));
                continue;
            }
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
    // Sim time goes forward message by message, and the server's time with it.
    assert!(poses.windows(2).all(|w| w[0] < w[1]), "{poses:?}");
    assert!(times.windows(2).all(|w| w[0] <= w[1]), "{times:?}");
    assert!(times.last() > times.first(), "{times:?}");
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
    let (_dir, original) = recorded("4");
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
    // Encoded as the recorder encodes: equal bytes are equal fields, bit for bit.
    let seen: Vec<Vec<u8>> = got
        .iter()
        .map(|m| {
            let mut b = Vec::new();
            sailbench_recorder::cdr::encode(m, &mut b).unwrap();
            b
        })
        .collect();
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
