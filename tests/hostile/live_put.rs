//! Hostile inputs: the live view's front door (slowloris clients, a flood of connections, a
//! subscribe of 100 000 entries), `put`'s message (unknown fields, duties out of range) and a
//! `kill_service` fault after the run's time limit (issue 35, defects 7 and 10).

use sailbench_params::ParamsFile;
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

use std::io::{Read, Write};
use std::net::TcpStream;
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use crate::common::*;
use crate::replay_live::{handshake, live_run_logged, next_json, Ws};
use sailbench_recorder::live::{MAX_CLIENTS, MAX_ENTRIES};
use serde_json::{json, Value};

/// Ends the run and returns every line of its error output still to come.
fn end_and_collect(run: Guard, lines: Receiver<String>) -> Vec<String> {
    drop(run);
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut all = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match lines.recv_timeout(left) {
            Ok(l) => all.push(l),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return all,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                panic!("the run's error output did not end within 30 s: {all:?}")
            }
        }
    }
}

/// A good viewer: the handshake, then the server's first message.
fn good_client(port: u16) -> Ws {
    let (mut ws, _) = wait_for(Duration::from_secs(30), || {
        handshake(port, "foxglove.sdk.v1").ok()
    })
    .expect("a good client could not connect");
    let info = next_json(&mut ws);
    assert_eq!(info["op"], "serverInfo", "{info}");
    ws
}

#[test]
fn a_slowloris_client_is_dropped_while_a_good_client_connects() {
    let (run, port, lines) = live_run_logged("600", "1");
    let mut slow = TcpStream::connect(("127.0.0.1", port)).unwrap();
    let me = slow.local_addr().unwrap().to_string();
    slow.set_read_timeout(Some(Duration::from_secs(1))).unwrap();
    // One byte of a head a second, far more often than any read timeout, and never the blank
    // line that ends it: only a deadline on the whole upgrade ends this.
    let head =
        b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n";
    let mut dropped = false;
    let mut good = None;
    for (i, b) in head.iter().cycle().enumerate().take(180) {
        if slow.write_all(&[*b]).is_err() {
            dropped = true;
            break;
        }
        if i == 1 {
            good = Some(good_client(port));
        }
        match slow.read(&mut [0u8; 256]) {
            Ok(0) => {
                dropped = true;
                break;
            }
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => {
                dropped = true;
                break;
            }
        }
    }
    assert!(good.is_some(), "no good client while the slow one trickled");
    assert!(
        dropped,
        "a client trickling its head for 180 s was still connected"
    );
    // The good client is still served.
    let mut ws = good.unwrap();
    assert_eq!(next_json(&mut ws)["op"], "advertise");
    let log = end_and_collect(run, lines);
    let said: Vec<&String> = log.iter().filter(|l| l.contains(&me)).collect();
    assert_eq!(said.len(), 1, "{log:?}");
    assert!(said[0].contains("did not complete"), "{said:?}");
}

#[test]
fn beyond_the_connection_cap_a_client_is_refused_by_name_and_served_after() {
    let (run, port, lines) = live_run_logged("600", "1");
    // Viewers that upgraded and then read nothing, as many as the cap.
    let held: Vec<Ws> = (0..MAX_CLIENTS).map(|_| good_client(port)).collect();
    let mut extra = TcpStream::connect(("127.0.0.1", port)).unwrap();
    extra
        .set_read_timeout(Some(Duration::from_secs(30)))
        .unwrap();
    let mut answer = Vec::new();
    let _ = extra.read_to_end(&mut answer);
    let answer = String::from_utf8_lossy(&answer);
    assert!(
        answer.starts_with("HTTP/1.1 503") && answer.contains(&format!("{MAX_CLIENTS} clients")),
        "client {} was answered {answer:?}",
        MAX_CLIENTS + 1
    );
    drop(held);
    // Their places free as the view sees them go.
    let mut ws = good_client(port);
    assert_eq!(next_json(&mut ws)["op"], "advertise");
    let log = end_and_collect(run, lines);
    assert!(
        log.iter()
            .any(|l| l.contains("refused") && l.contains(&format!("{MAX_CLIENTS} clients"))),
        "{log:?}"
    );
}

/// A subscribe of `entries` (subscription id, channel id) as a text message.
fn subscribe(entries: impl Iterator<Item = (u64, u64)>) -> tungstenite::Message {
    let subs: Vec<Value> = entries
        .map(|(id, c)| json!({"id": id, "channelId": c}))
        .collect();
    let text = json!({"op": "subscribe", "subscriptions": subs}).to_string();
    tungstenite::Message::Text(text.into())
}

#[test]
fn a_subscribe_of_100_000_entries_makes_a_bounded_number_of_log_lines() {
    let (run, port, lines) = live_run_logged("600", "1");
    let mut ws = good_client(port);
    let advertise = next_json(&mut ws);
    assert_eq!(advertise["op"], "advertise", "{advertise}");
    let pose = advertise["channels"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["topic"] == "env/pose")
        .and_then(|c| c["id"].as_u64())
        .expect("env/pose advertised");
    let unknown = |n: u64| (0..n).map(|i| (100 + i, 1_000_000 + i));
    // Over the entry cap, under the size cap: ignored, the client stays.
    ws.send(subscribe(unknown(1000))).unwrap();
    // Channels never advertised beside a good one: the good one stands.
    ws.send(subscribe(unknown(20).chain([(1, pose)]))).unwrap();
    let mut served = false;
    for _ in 0..10_000 {
        if let tungstenite::Message::Binary(b) = ws.read().expect("server message") {
            if b[0] == 0x01 && b[1..5] == 1u32.to_le_bytes() {
                served = true;
                break;
            }
        }
    }
    assert!(served, "no pose for the good subscription");
    // 100 000 entries, some 3 MB in one message: the client is disconnected.
    let mut flood = good_client(port);
    let _ = flood.send(subscribe((0..100_000).map(|i| (i, 1 + i % 13))));
    for _ in 0..10_000 {
        if flood.read().is_err() {
            break;
        }
    }
    let log = end_and_collect(run, lines);
    assert!(
        log.iter()
            .any(|l| l.contains("1000 entries") && l.contains(&MAX_ENTRIES.to_string())),
        "{log:?}"
    );
    assert!(
        log.iter().any(|l| l.contains("did not advertise")),
        "{log:?}"
    );
    assert!(log.iter().any(|l| l.contains("disconnected")), "{log:?}");
    // One line per bad message, and the run's own few.
    assert!(
        log.len() <= 20,
        "{} lines: {:?}",
        log.len(),
        &log[..log.len().min(40)]
    );
}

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
