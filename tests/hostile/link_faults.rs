//! Faults on the PC–Pi link, without netem: the PC and the Pi sides of a secured rig
//! (`pi-emulated`: QUIC with mutual TLS and the access rules) as two `rig up` processes on
//! loopback, the Pi's endpoint pointed at a user-space proxy (`sailbench_bus::fault_link`,
//! the library behind `sailbench link-proxy`) that forwards to the PC's router and delays,
//! throttles, stalls or cuts the datagrams. For a lockstep run and a real-time run under
//! each fault: what the PC says (success or a named failure), whether a record is written
//! (none for a failed run), and whether and why the Pi's failsafe engaged.
//!
//! The assertions are qualitative; the figures (how long after the fault the failsafe
//! engaged, how long the run took) are printed as `link-fault:` lines and tabulated in
//! docs/link-faults.md.

use crate::common;

use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use common::*;
use sailbench_bus::fault_link::{FaultLink, Faults, LinkConfig, Protocol};

static NEXT: AtomicU32 = AtomicU32::new(0);

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Clock {
    Lockstep,
    Realtime,
}

/// When and what the test does to the link once the run is under way.
#[derive(Debug, Clone, Copy)]
enum Act {
    /// Nothing beyond the proxy's own faults.
    None,
    /// Both directions stalled for this long.
    Stall(Duration),
    /// The link cut for good.
    Cut,
}

/// What one run under one fault did.
struct Outcome {
    /// The PC side's exit: `None` when it did not end in time (then it was stopped).
    pc_ok: Option<bool>,
    pc: String,
    pi: String,
    /// The record the PC wrote, if any.
    record: Option<serde_json::Value>,
    /// The Pi's failsafe line, and its wall time after the act (ms).
    failsafe: Option<(String, f64)>,
    /// The PC's "lost peer" line after the act (ms).
    lost_peer_ms: Option<f64>,
    /// Wall time of the whole PC run, s.
    run_s: f64,
}

/// The rig for `clock`: the shipped lockstep `pi-emulated`, or the same layout in real time.
fn rig_file(dir: &Path, clock: Clock) -> String {
    match clock {
        Clock::Lockstep => "pi-emulated".into(),
        Clock::Realtime => {
            let text = std::fs::read_to_string(repo_path("hil-rigs/rigs/pi-emulated.toml"))
                .expect("pi-emulated.toml")
                .replace("clock = \"lockstep\"", "clock = \"realtime\"")
                .replace("certs_dir = \"certs\"", "certs_dir = \"unused\"");
            assert!(text.contains("clock = \"realtime\""));
            let p = dir.join("pi-emulated-rt.toml");
            std::fs::write(&p, text).expect("rig file");
            p.display().to_string()
        }
    }
}

/// The two sides of `clock`'s rig with the proxy between them, faults `faults` from its
/// start and `act` once the run is under way.
fn sail(clock: Clock, faults: Faults, act: Act, tag: &str) -> Outcome {
    let dir = tempfile::tempdir().expect("tempdir");
    let certs = make_certs(dir.path(), "127.0.0.1");
    let rig = rig_file(dir.path(), clock);
    let bus_rig = format!("lf{tag}{}", NEXT.fetch_add(1, Ordering::Relaxed));
    let pc_port = free_port();
    let link = FaultLink::start(LinkConfig {
        protocol: Protocol::Udp,
        listen: format!("127.0.0.1:{}", free_port()).parse().unwrap(),
        to: format!("127.0.0.1:{pc_port}").parse().unwrap(),
        up: faults,
        down: faults,
        seed: 11,
    })
    .expect("the proxy");
    let record = dir.path().join("record.json");
    let common = |ep: String| {
        let mut a = s(&["rig", "up", &rig, "--endpoint", &ep, "--bus-rig", &bus_rig]);
        a.extend(s(&["--certs", &certs.display().to_string()]));
        a.extend(s(&["--timeout-s", "10"]));
        a
    };
    let mut pc_args = common(format!("quic/127.0.0.1:{pc_port}"));
    pc_args.extend(s(&[
        "--side",
        "pc",
        "--record",
        &record.display().to_string(),
    ]));
    pc_args.extend(s(&RECORD_RUN));
    if clock == Clock::Realtime {
        pc_args.extend(s(&["--duration-s", "14"]));
    }
    let mut pi_args = common(format!("quic/{}", link.local_addr()));
    pi_args.extend(s(&["--side", "pi"]));
    // Standard error into the collected lines too: the PC names its failure there.
    let at_root = |args: &[String]| {
        let mut c = std::process::Command::new("sh");
        c.args(["-c", "exec \"$0\" \"$@\" 2>&1", BIN])
            .args(args)
            .stdin(std::process::Stdio::null())
            .current_dir(env!("CARGO_MANIFEST_DIR"));
        c
    };
    let started = Instant::now();
    let mut pc = Live::spawn(at_root(&pc_args));
    let pi = Live::spawn(at_root(&pi_args));
    let joined = pc.wait_line(&["peer 'devices' up"], Duration::from_secs(60));
    assert!(
        joined.is_some(),
        "the Pi never joined through the proxy:\n{}\n--- pi:\n{}",
        pc.text(),
        pi.text()
    );
    // Under way: the real-time clock has run 3 s; the lockstep run has carried a few
    // thousand datagrams from the Pi (its step-dones and readings).
    match clock {
        Clock::Realtime => {
            let _ = pc.wait_line(&["rig: t = 3."], Duration::from_secs(30));
        }
        Clock::Lockstep => {
            let _ = wait_for(Duration::from_secs(60), || {
                (link.stats().up.forwarded > 3000).then_some(())
            });
        }
    }
    let acted = Instant::now();
    match act {
        Act::None => {}
        Act::Stall(d) => link.stall(d),
        Act::Cut => link.cut(),
    }
    let status = pc.wait(Duration::from_secs(240));
    let run_s = started.elapsed().as_secs_f64();
    // The first of each line after the act (a peer may be reported lost while it joins).
    let after = |who: &Live, needle: &str, wait: Duration| {
        wait_for(wait, || {
            who.lines
                .lock()
                .unwrap()
                .iter()
                .find(|(at, l)| *at >= acted && l.contains(needle))
                .cloned()
        })
    };
    let failsafe = after(&pi, "devices: failsafe engaged", Duration::from_secs(3))
        .map(|(at, l)| (l, at.duration_since(acted).as_secs_f64() * 1e3));
    let lost_peer_ms = after(&pc, "lost peer 'devices'", Duration::from_millis(50))
        .map(|(at, _)| at.duration_since(acted).as_secs_f64() * 1e3);
    let record = std::fs::read_to_string(&record)
        .ok()
        .map(|t| serde_json::from_str(&t).expect("the record is JSON"));
    let stats = link.stats();
    let out = Outcome {
        pc_ok: status.map(|s| s.success()),
        pc: pc.text(),
        pi: pi.text(),
        record,
        failsafe,
        lost_peer_ms,
        run_s,
    };
    eprintln!(
        "link-fault: {clock:?} {tag}: pc {} in {:.1} s; record {}; failsafe {}; lost peer {}; proxy up {} down {} datagrams, {} lost in stalls/cuts, {} to the queue",
        match out.pc_ok {
            Some(true) => "succeeded".to_string(),
            Some(false) => format!("failed ({})", failure_line(&out.pc)),
            None => "did not end".to_string(),
        },
        out.run_s,
        out.record.as_ref().map_or("none".to_string(), |r| format!("finished={} loops={}", r["finished"], r["loops"].as_array().map_or(0, |l| l.len()))),
        out.failsafe.as_ref().map_or("none".to_string(), |(l, ms)| format!("{ms:.0} ms after the fault: {}", l.trim())),
        out.lost_peer_ms.map_or("none".to_string(), |ms| format!("{ms:.0} ms after the fault")),
        stats.up.forwarded,
        stats.down.forwarded,
        stats.up.blacked_out + stats.down.blacked_out,
        stats.up.queue_dropped + stats.down.queue_dropped,
    );
    out
}

/// The line of the PC's output that names its failure.
fn failure_line(text: &str) -> String {
    text.lines()
        .rev()
        .find(|l| l.starts_with("sailbench: error:"))
        .unwrap_or("")
        .trim()
        .to_string()
}

/// The record of the same run in one process (`hal-emulated`): what a lockstep run over
/// any link must give.
fn reference_record() -> serde_json::Value {
    serde_json::from_str(&one_process_record()).expect("json")
}

/// After a fault the Pi went safe and the PC named the lost peer.
fn assert_safe_and_lost(o: &Outcome, what: &str) {
    assert!(o.failsafe.is_some(), "{what}: no failsafe:\n{}", o.pi);
    assert!(
        o.lost_peer_ms.is_some(),
        "{what}: the PC did not name the lost peer:\n{}",
        o.pc
    );
}

fn assert_good(o: &Outcome, what: &str) {
    assert_eq!(
        o.pc_ok,
        Some(true),
        "{what}: the PC side failed:\n{}\n--- pi:\n{}",
        o.pc,
        o.pi
    );
    assert!(o.record.is_some(), "{what}: no record:\n{}", o.pc);
}

/// A failed run: a named failure, nothing recorded, the Pi safe.
fn assert_failed_safe(o: &Outcome, what: &str, names: &[&str]) {
    assert_eq!(
        o.pc_ok,
        Some(false),
        "{what}: the PC side did not fail:\n{}\n--- pi:\n{}",
        o.pc,
        o.pi
    );
    assert!(
        names.iter().any(|n| o.pc.contains(n)),
        "{what}: the failure names none of {names:?}:\n{}",
        o.pc
    );
    assert!(
        o.record.is_none(),
        "{what}: a failed run left a record: {:?}",
        o.record
    );
    assert!(
        o.failsafe.is_some(),
        "{what}: the Pi did not go safe:\n{}",
        o.pi
    );
}

#[test]
fn lockstep_under_delay_jitter_and_a_short_stall_gives_the_record_of_one_process() {
    let reference = reference_record();
    let delay = Faults {
        delay: Duration::from_millis(5),
        jitter: Duration::from_millis(5),
        ..Faults::default()
    };
    let o = sail(Clock::Lockstep, delay, Act::None, "delay");
    assert_good(&o, "delay 5 ms + jitter 5 ms");
    assert_eq!(o.record.as_ref(), Some(&reference), "delay changed the run");
    let o = sail(
        Clock::Lockstep,
        Faults::default(),
        Act::Stall(Duration::from_millis(500)),
        "stall-short",
    );
    assert_good(&o, "a 0.5 s stall");
    assert_eq!(
        o.record.as_ref(),
        Some(&reference),
        "a short stall changed the run"
    );
}

#[test]
fn lockstep_under_a_throttled_link_gives_the_record_of_one_process() {
    let reference = reference_record();
    let rate = Faults {
        rate_bytes_s: Some(RATE),
        ..Faults::default()
    };
    let o = sail(Clock::Lockstep, rate, Act::None, "rate");
    assert_good(&o, "a throttled link");
    assert_eq!(
        o.record.as_ref(),
        Some(&reference),
        "the throttle changed the run"
    );
}

/// The throttle of the throttle tests, bytes/s each way.
const RATE: u64 = 8_000_000;

#[test]
fn lockstep_under_a_long_stall_or_a_cut_fails_by_name_records_nothing_and_the_pi_goes_safe() {
    let o = sail(
        Clock::Lockstep,
        Faults::default(),
        Act::Stall(Duration::from_secs(15)),
        "stall-long",
    );
    let lost = "sailbench: error: lost peer 'devices'";
    assert_failed_safe(&o, "a 15 s stall", &[lost]);
    let o = sail(Clock::Lockstep, Faults::default(), Act::Cut, "cut");
    assert_failed_safe(&o, "a cut", &[lost]);
}

#[test]
fn realtime_under_delay_and_throttle_runs_on_without_a_failsafe() {
    let delay = Faults {
        delay: Duration::from_millis(5),
        jitter: Duration::from_millis(5),
        ..Faults::default()
    };
    for (f, tag) in [
        (delay, "delay"),
        (
            Faults {
                rate_bytes_s: Some(RATE),
                ..Faults::default()
            },
            "rate",
        ),
    ] {
        let o = sail(Clock::Realtime, f, Act::None, tag);
        assert_good(&o, tag);
        assert!(
            o.failsafe.is_none(),
            "{tag}: the failsafe engaged:\n{}",
            o.pi
        );
    }
}

#[test]
fn realtime_under_a_stall_or_a_cut_goes_safe_and_the_pc_names_the_lost_peer() {
    // Longer than the failsafe's 200 ms, shorter than the 1 s lease: the boat goes safe on
    // the command timeout and the run goes on.
    let o = sail(
        Clock::Realtime,
        Faults::default(),
        Act::Stall(Duration::from_millis(600)),
        "stall-short",
    );
    let (line, _) = o
        .failsafe
        .as_ref()
        .unwrap_or_else(|| panic!("a 0.6 s stall did not engage the failsafe:\n{}", o.pi));
    assert!(line.contains("command-timeout"), "{line}");
    let o = sail(
        Clock::Realtime,
        Faults::default(),
        Act::Stall(Duration::from_secs(5)),
        "stall-long",
    );
    assert_safe_and_lost(&o, "a 5 s stall");
    let o = sail(Clock::Realtime, Faults::default(), Act::Cut, "cut");
    assert_safe_and_lost(&o, "a cut");
}

/// `sailbench link-proxy` refuses to start without both addresses, names a bad one, and
/// forwards what it is given.
#[test]
fn the_link_proxy_verb_wants_both_addresses_and_forwards() {
    let refusals: [(&[&str], &[&str]); 4] = [
        (&["--listen", "127.0.0.1:1"], &["--to"]),
        (
            &["--listen", "lab-pi:7447", "--to", "127.0.0.1:7447"],
            &["\"lab-pi:7447\"", "IP:PORT"],
        ),
        (
            &["--listen", "127.0.0.1:1", "--to", "127.0.0.1:7447"],
            &["--proto"],
        ),
        (
            &[
                "--listen",
                "tcp/127.0.0.1:1",
                "--to",
                "127.0.0.1:2",
                "--reorder",
                "0.1",
            ],
            &["reorder", "udp"],
        ),
    ];
    for (args, names) in refusals {
        let mut a = s(&["link-proxy"]);
        a.extend(s(args));
        run_refused(&a, Duration::from_secs(30), names);
    }

    // A datagram through the verb, delayed, and its stats printed at the end.
    let server = std::net::UdpSocket::bind("127.0.0.1:0").expect("server");
    server
        .set_read_timeout(Some(Duration::from_secs(10)))
        .expect("timeout");
    let port = free_port();
    let listen = format!("udp/127.0.0.1:{port}");
    let to = server.local_addr().expect("addr").to_string();
    let mut proxy = Live::spawn(sailbench(&s(&[
        "link-proxy",
        "--listen",
        &listen,
        "--to",
        &to,
        "--delay-ms",
        "20",
        "--duration-s",
        "3",
    ])));
    assert!(
        proxy
            .wait_line(&["link-proxy: udp"], Duration::from_secs(20))
            .is_some(),
        "{}",
        proxy.text()
    );
    let client = std::net::UdpSocket::bind("127.0.0.1:0").expect("client");
    client.send_to(b"ping", ("127.0.0.1", port)).expect("send");
    let mut buf = [0u8; 8];
    let (n, _) = server
        .recv_from(&mut buf)
        .expect("the datagram came through");
    assert_eq!(&buf[..n], b"ping");
    assert!(proxy
        .wait(Duration::from_secs(30))
        .is_some_and(|s| s.success()));
    assert!(
        proxy.text().contains("up: 1 forwarded (4 bytes)"),
        "{}",
        proxy.text()
    );
}
