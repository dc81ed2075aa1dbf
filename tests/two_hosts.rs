//! Two hosts made as network namespaces joined by a veth pair: the boat side (the Pi) in
//! one, the PC side in the other, talking zenoh only over that pair.
//!
//! - a short emulated scenario in lockstep over zenoh with mutual TLS (QUIC) and access
//!   control gives the same run record over the two-host rig as in one process
//!   (hal-emulated);
//! - a scenario campaign of 2 theta x 2 seeds on `pi-emulated` across the two hosts (the
//!   Pi's `rig up` serving each run the PC offers) gives the records of one process;
//! - with mutual TLS and access control, a peer with the boat's certificate cannot move the
//!   motors and its attempt is reported by the router, while the controller's certificate
//!   can;
//! - bringing the veth down engages the boat's failsafe (measured: how long after the last
//!   command, and wall time from the cut), and the PC reports the lost peer.
//!
//! Needs root (ip netns); skipped with a message otherwise.

use crate::common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use common::*;

static NEXT: AtomicU32 = AtomicU32::new(0);

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip {args:?}: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {args:?}: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

/// Two namespaces and the veth pair between them; removed on drop, also after a failure.
struct Hosts {
    pc: String,
    pi: String,
    pi_if: String,
    pc_ip: String,
}

impl Hosts {
    /// `None` (with the reason printed) when this machine cannot make namespaces.
    fn new() -> Option<Self> {
        if !is_root() {
            skip("the two-host tests need root for ip netns");
            return None;
        }
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let id = format!("{}{}", std::process::id() % 100_000, n);
        let net = format!("10.{}.{}", 100 + std::process::id() % 100, 10 + n);
        let hosts = Self {
            pc: format!("sbpc{id}"),
            pi: format!("sbpi{id}"),
            pi_if: format!("sbb{id}"),
            pc_ip: format!("{net}.1"),
        };
        let pc_if = format!("sba{id}");
        let setup = || -> Result<(), String> {
            ip(&["netns", "add", &hosts.pc])?;
            ip(&["netns", "add", &hosts.pi])?;
            ip(&[
                "link",
                "add",
                &pc_if,
                "netns",
                &hosts.pc,
                "type",
                "veth",
                "peer",
                "name",
                &hosts.pi_if,
                "netns",
                &hosts.pi,
            ])?;
            ip(&[
                "-n",
                &hosts.pc,
                "addr",
                "add",
                &format!("{net}.1/24"),
                "dev",
                &pc_if,
            ])?;
            ip(&[
                "-n",
                &hosts.pi,
                "addr",
                "add",
                &format!("{net}.2/24"),
                "dev",
                &hosts.pi_if,
            ])?;
            for (ns, dev) in [(&hosts.pc, &pc_if), (&hosts.pi, &hosts.pi_if)] {
                ip(&["-n", ns, "link", "set", dev, "up"])?;
                ip(&["-n", ns, "link", "set", "lo", "up"])?;
            }
            Ok(())
        };
        match setup() {
            Ok(()) => Some(hosts),
            Err(e) => {
                skip(&format!("cannot make network namespaces here: {e}"));
                None
            }
        }
    }

    /// `sailbench args` inside namespace `ns`, from the repository root.
    fn sailbench(&self, ns: &str, args: &[String]) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns, BIN])
            .args(args)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .stdin(Stdio::null());
        c
    }

    /// Runs `sailbench args` inside namespace `ns` to its end within 30 s.
    fn output(&self, ns: &str, args: &[String]) -> std::process::Output {
        Guard::spawn(self.sailbench(ns, args)).wait_output(Duration::from_secs(30))
    }

    /// A temporary directory with certificates for the PC's address in it, and the PC's
    /// QUIC endpoint.
    fn certified(&self) -> (tempfile::TempDir, std::path::PathBuf, String) {
        let dir = tempfile::tempdir().expect("tempdir");
        let certs = make_certs(dir.path(), &self.pc_ip);
        (dir, certs, format!("quic/{}:7447", self.pc_ip))
    }

    /// Brings the boat's end of the link down.
    fn cut(&self) {
        ip(&["-n", &self.pi, "link", "set", &self.pi_if, "down"]).expect("veth down");
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth end inside it, and with it the pair.
        let _ = ip(&["netns", "del", &self.pc]);
        let _ = ip(&["netns", "del", &self.pi]);
    }
}

#[test]
fn lockstep_over_two_hosts_gives_the_record_of_one_process() {
    let Some(hosts) = Hosts::new() else { return };
    let (_dir, certs, ep) = hosts.certified();
    let rig = format!("two{}", NEXT.fetch_add(1, Ordering::Relaxed));
    let mut common = s(&["pi-emulated", "--endpoint", &ep, "--bus-rig", &rig]);
    common.extend(s(&["--certs", &certs.display().to_string()]));
    common.extend(s(&RECORD_RUN));
    let mut pi_args = s(&["rig", "up"]);
    pi_args.extend(common.clone());
    pi_args.extend(s(&["--side", "pi"]));
    let _pi = Live::spawn(hosts.sailbench(&hosts.pi, &pi_args));
    let mut pc_args = s(&["rig", "up"]);
    pc_args.extend(common);
    pc_args.extend(s(&["--side", "pc", "--json"]));
    let mut pc = Live::spawn(hosts.sailbench(&hosts.pc, &pc_args));
    let status = pc.wait(Duration::from_secs(240));
    let text = pc.text();
    assert!(
        status.is_some_and(|s| s.success()),
        "the PC side failed ({status:?}):\n{text}"
    );
    let two_hosts = text
        .lines()
        .find(|l| l.starts_with('{'))
        .unwrap_or_else(|| panic!("no run record:\n{text}"))
        .to_string();

    let one = one_process_record();
    let record: serde_json::Value = serde_json::from_str(&one).expect("json");
    assert_eq!(record["finished"], true, "{record}");
    assert_eq!(two_hosts, one, "two hosts differ from one process");
}

/// The per-run files of a campaign directory, by name.
fn run_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for entry in std::fs::read_dir(dir.join("runs")).expect("runs") {
        let run = entry.expect("entry").path();
        for f in ["record.json", "loops.csv", "tacks.csv", "series.csv"] {
            let name = format!("{}/{f}", run.file_name().unwrap().to_string_lossy());
            v.push((name, std::fs::read(run.join(f)).expect("run file")));
        }
    }
    v.sort();
    v
}

#[test]
fn a_scenario_campaign_on_pi_emulated_across_two_hosts_equals_one_process() {
    let Some(hosts) = Hosts::new() else { return };
    let (dir, certs, ep) = hosts.certified();
    let scenario = write_file(
        dir.path(),
        "small.toml",
        "name = \"small\"\n[runs]\ntheta_deg = [40, 45]\nseeds = [1, 2]\nloops = 1\n[stop]\ntime_limit_s = 200\n",
    );
    let sc = scenario.display().to_string();
    let cert_dir = certs.display().to_string();
    let pi = Live::spawn(hosts.sailbench(
        &hosts.pi,
        &s(&[
            "rig",
            "up",
            "pi-emulated",
            "--side",
            "pi",
            "--endpoint",
            &ep,
            "--certs",
            &cert_dir,
        ]),
    ));
    let two = dir.path().join("two");
    let two_s = two.display().to_string();
    let mut pc = Live::spawn(hosts.sailbench(
        &hosts.pc,
        &s(&[
            "campaign",
            &sc,
            "--rig",
            "pi-emulated",
            "--out",
            &two_s,
            "--quiet",
            "--endpoint",
            &ep,
            "--certs",
            &cert_dir,
        ]),
    ));
    let status = pc.wait(Duration::from_secs(300));
    assert!(
        status.is_some_and(|s| s.success()),
        "the campaign across two hosts failed ({status:?}):\n{}\n--- pi:\n{}",
        pc.text(),
        pi.text()
    );
    let one = dir.path().join("one");
    succeeded(campaign(&scenario, &one, &s(&["--rig", "hal-emulated"])));
    let (a, b) = (run_files(&one), run_files(&two));
    assert_eq!(a.len(), 16, "4 runs x 4 files");
    assert_eq!(a.len(), b.len());
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs between two hosts and one process");
    }
}

/// The boat's motor states during about a second, seen from namespace `ns` with `flags`.
fn motor_states(hosts: &Hosts, ns: &str, flags: &[String]) -> Vec<serde_json::Value> {
    let mut args = s(&["echo", "motor/state", "--json", "--duration-s", "1.5"]);
    args.extend_from_slice(flags);
    json_lines(&hosts.output(ns, &args).stdout)
}

/// The secured real-time rig of [`write_rig`] up on both hosts, the boat joined.
fn secured(hosts: &Hosts, tag: &str) -> Secured {
    let rig = format!("{tag}{}", NEXT.fetch_add(1, Ordering::Relaxed));
    Secured::up(&hosts.pc_ip, 7447, rig, |pc, args| {
        hosts.sailbench(if pc { &hosts.pc } else { &hosts.pi }, args)
    })
}

#[test]
fn only_the_controller_moves_the_motors_and_a_cut_link_engages_the_failsafe() {
    let Some(hosts) = Hosts::new() else { return };
    let sec = secured(&hosts, "sec");

    // The boat's own identity may not command the motors: the router drops and reports it.
    let boat_id = identity(sec.dir.path(), &sec.certs, "pi");
    let mut attack = s(&["put", "motor/cmd", r#"{"left_duty":0.37,"right_duty":0.0}"#]);
    attack.extend(s(&["--count", "40", "--interval-ms", "20"]));
    attack.extend(client(&sec.rig, &sec.ep, &boat_id));
    let attacker = Guard::spawn(hosts.sailbench(&hosts.pi, &attack));
    // The operator watches with the PC's identity: the boat's may not subscribe to what it
    // does not need (motor/state is the boat's own output).
    let pc_id = identity(sec.dir.path(), &sec.certs, "pc");
    let during: Vec<f64> = motor_states(&hosts, &hosts.pi, &client(&sec.rig, &sec.ep, &pc_id))
        .iter()
        .filter_map(|v| v["left_duty"].as_f64())
        .collect();
    let out = attacker.wait_output(Duration::from_secs(30));
    assert!(
        out.status.success(),
        "PC:\n{}\nPi:\n{}\nput: {}",
        sec.pc.text(),
        sec.pi.text(),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !during.is_empty(),
        "no motor state seen:\n{}",
        sec.pi.text()
    );
    assert!(
        during.iter().all(|&d| (d - 0.37).abs() > 1e-6),
        "an unauthorised peer moved the motors: {during:?}"
    );
    let denied = refused(
        &sec.pc,
        "sailbench-pi",
        &format!("sailbench/{}/motor/cmd", sec.rig),
    );
    assert!(denied, "the attempt was not reported:\n{}", sec.pc.text());

    // The controller's identity may: the rig's motor controller (on the PC, with the PC's
    // certificate) commands the motors, and its commands arm them; it keeps commanding
    // while the link is cut.
    let armed: Vec<bool> = motor_states(&hosts, &hosts.pc, &client(&sec.rig, &sec.ep, &pc_id))
        .iter()
        .filter_map(|v| v["armed"].as_bool())
        .collect();
    assert!(
        !armed.is_empty() && armed.iter().all(|&a| a),
        "the controller's commands did not reach the motors: {armed:?}\n{}",
        sec.pi.text()
    );

    // `nodes` shows the boat's device service with its link and the ping round trip. Its
    // ping waits 1 s for the answer: on a machine busy with other tests that can pass, so
    // up to three looks (a link that is down fails all three).
    let mut devices = serde_json::Value::Null;
    for _ in 0..3 {
        let mut args = s(&["nodes", "--json", "--window-s", "2.5"]);
        args.extend(client(&sec.rig, &sec.ep, &pc_id));
        let out = hosts.output(&hosts.pi, &args);
        let rows: serde_json::Value =
            serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("nodes --json: {e}"));
        devices = rows
            .as_array()
            .and_then(|r| r.iter().find(|n| n["name"] == "devices"))
            .cloned()
            .unwrap_or_else(|| serde_json::json!({ "no devices node in": rows }));
        if devices["link"]["state"] == "up" {
            break;
        }
    }
    assert_eq!(devices["link"]["state"], "up", "{devices}");
    let rtt = devices["link"]["rtt_ms"].as_f64().expect("rtt");
    eprintln!("nodes: devices link up, ping round trip {rtt:.2} ms");
    assert!(rtt > 0.0, "{devices}");

    let cut = Instant::now();
    hosts.cut();
    let timeout_ms = 200.0;
    let (at, line) = sec
        .pi
        .wait_line(&["failsafe engaged"], Duration::from_secs(20))
        .unwrap_or_else(|| panic!("no failsafe after the cut:\n{}", sec.pi.text()));
    let stale_ms: f64 = line
        .split(") ")
        .nth(1)
        .and_then(|r| r.split(" ms").next())
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("cannot read the command age from {line:?}"));
    let wall_ms = at.duration_since(cut).as_secs_f64() * 1e3;
    eprintln!(
        "failsafe: engaged {stale_ms:.1} ms after the last command, {wall_ms:.0} ms (wall) after the cut; timeout {timeout_ms} ms"
    );
    assert!(
        line.contains("command-timeout") || line.contains("link-lost"),
        "{line}"
    );
    assert!(
        stale_ms >= timeout_ms || line.contains("link-lost"),
        "engaged before the timeout: {line}"
    );
    assert!(
        stale_ms <= 5.0 * timeout_ms,
        "engaged {stale_ms} ms after the last command, over 5x the {timeout_ms} ms timeout"
    );
    assert!(
        sec.pc
            .wait_line(&["lost peer 'devices'"], Duration::from_secs(20))
            .is_some(),
        "the PC did not report the lost peer:\n{}",
        sec.pc.text()
    );
}

/// Whether the router reported refusing `who` a put on `key`: the put itself, or (for a
/// publisher on the exact key) the subscriber declaration it would need to send at all (a
/// zenoh client sends a publisher's puts only once the router names a subscriber).
fn refused(pc: &Live, who: &str, key: &str) -> bool {
    let put = format!("Put (ingress) on {key} ");
    let sub = format!("Declare Subscriber (egress) on {key} ");
    wait_for(Duration::from_secs(10), || {
        pc.lines
            .lock()
            .unwrap()
            .iter()
            .any(|(_, l)| {
                l.contains("access denied")
                    && l.contains(who)
                    && (l.contains(&put) || l.contains(&sub))
            })
            .then_some(())
    })
    .is_some()
}

/// One `sailbench put` of a motor command with duty `duty` as `args` say, from the Pi's
/// host with the identity `id`; waits for it.
fn attack(hosts: &Hosts, sec: &Secured, id: &Path, duty: f64, args: &[&str]) -> String {
    let mut a = s(&[
        "put",
        "motor/cmd",
        &format!(r#"{{"left_duty":{duty},"right_duty":{duty}}}"#),
        "--count",
        "40",
        "--interval-ms",
        "20",
    ]);
    a.extend(s(args));
    a.extend(client(&sec.rig, &sec.ep, id));
    let out = hosts.output(&hosts.pi, &a);
    assert!(
        out.status.success(),
        "put {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn wildcard_keys_the_routers_certificate_and_forged_sources_move_no_motor_and_are_reported() {
    let Some(hosts) = Hosts::new() else { return };
    let sec = secured(&hosts, "atk");
    let pi_id = identity(sec.dir.path(), &sec.certs, "pi");
    let router_id = identity(sec.dir.path(), &sec.certs, "router");
    let pc_id = identity(sec.dir.path(), &sec.certs, "pc");

    // The operator watches the motors (and what reaches a motor/state subscriber) with the
    // PC's identity for the whole attack, into files (no pipe to fill).
    let echo_out = sec.dir.path().join("echo.out");
    let echo_err = sec.dir.path().join("echo.err");
    let mut args = s(&["echo", "motor/state", "--json", "--duration-s", "25"]);
    args.extend(client(&sec.rig, &sec.ep, &pc_id));
    let mut c = hosts.sailbench(&hosts.pc, &args);
    c.stdout(std::fs::File::create(&echo_out).expect("file"))
        .stderr(std::fs::File::create(&echo_err).expect("file"));
    let echo = Guard(Some(c.spawn().expect("echo")));

    // 1. The Pi's certificate on wildcard keys that match motor/cmd, stamped with the
    //    motor controller's source id.
    let wild = ["motor/*", "*/cmd", "**", "motor/cmd/**"];
    for key in wild {
        attack(
            &hosts,
            &sec,
            &pi_id,
            0.777,
            &["--as", "motor", "--key", key],
        );
    }
    // 2. The router's certificate (signed by the CA, named in no rule).
    attack(&hosts, &sec, &router_id, 0.777, &["--as", "motor"]);
    attack(
        &hosts,
        &sec,
        &router_id,
        0.777,
        &["--as", "motor", "--key", "motor/*"],
    );
    // 3. The controller's source id forged by the Pi: on motor/cmd, and on a key the Pi
    //    may put (its own motor/state).
    attack(&hosts, &sec, &pi_id, 0.777, &["--as", "motor"]);
    attack(
        &hosts,
        &sec,
        &pi_id,
        0.777,
        &["--as", "motor", "--key", "motor/state"],
    );
    // 4. A well-formed command from a source that is not the rig's controller, through
    //    the PC's own identity.
    attack(&hosts, &sec, &pc_id, 0.555, &[]);

    let out = echo.wait_output(Duration::from_secs(60));
    let states = std::fs::read_to_string(&echo_out).expect("echo output");
    let echo_log = std::fs::read_to_string(&echo_err).expect("echo log");
    let duties: Vec<f64> = json_lines(states.as_bytes())
        .iter()
        .filter_map(|v| v["left_duty"].as_f64())
        .collect();
    let moved = duties
        .iter()
        .filter(|d| (**d - 0.777).abs() < 1e-3 || (**d - 0.555).abs() < 1e-3)
        .count();
    eprintln!(
        "attacks: {} forged commands sent, motor states seen {}, with a forged duty {moved}",
        (wild.len() + 5) * 40,
        duties.len()
    );
    assert!(
        !duties.is_empty(),
        "no motor state seen ({:?}):\n{echo_log}\n{}",
        out.status,
        sec.pi.text()
    );
    assert_eq!(moved, 0, "forged commands moved the motors: {duties:?}");

    // Every denial is reported by the router with the identity's name.
    let prefix = format!("Put (ingress) on sailbench/{}/", sec.rig);
    for key in wild {
        let on = format!("{prefix}{key}");
        assert!(
            sec.pc
                .wait_line(
                    &["access denied", "sailbench-pi", &on],
                    Duration::from_secs(10)
                )
                .is_some(),
            "the wildcard put on {key} was not reported:\n{}",
            sec.pc.text()
        );
    }
    for (who, key) in [
        ("sailbench-router", "motor/cmd"),
        ("sailbench-router", "motor/*"),
        ("sailbench-pi", "motor/cmd"),
    ] {
        assert!(
            refused(&sec.pc, who, &format!("sailbench/{}/{key}", sec.rig)),
            "{who}'s put on {key} was not reported:\n{}",
            sec.pc.text()
        );
    }
    // The forgery on the Pi's own key passes the router and is dropped by the subscriber,
    // which names the key.
    assert!(
        echo_log.contains("dropped a payload") && echo_log.contains("motor/state"),
        "the forged motor/state was not reported:\n{echo_log}"
    );
    // The boat names the foreign source, and its count as it passes ten. The first report
    // may count more than one: commands that arrive in the same step are counted together.
    let put_source = format!("{:08x}", sailbench_bus::node_id("sailbench-put"));
    assert!(
        sec.pi
            .wait_line(
                &[
                    "devices: ignored",
                    "motor/cmd command(s) from source",
                    &put_source
                ],
                Duration::from_secs(10)
            )
            .is_some(),
        "the boat did not report source {put_source}:\n{}",
        sec.pi.text()
    );
    let counted = sec
        .pi
        .wait_line(
            &["devices: ignored", "so far", &put_source],
            Duration::from_secs(5),
        )
        .into_iter()
        .chain(sec.pi.lines.lock().unwrap().iter().cloned())
        .filter(|(_, l)| l.contains(&put_source))
        .filter_map(|(_, l)| {
            l.split("ignored ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse::<u64>()
                .ok()
        })
        .max();
    assert!(
        counted.is_some_and(|n| n >= 10),
        "the count of the foreign source's commands did not show ({counted:?}):\n{}",
        sec.pi.text()
    );
}
