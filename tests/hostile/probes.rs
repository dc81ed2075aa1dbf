//! Hostile inputs: probes (see tests/hostile/mod.rs).
//!
//! The probes of the last attack that held, pinned so they stay held, and the four things
//! left alone before it (a campaign's denials, `topics` on a secured rig, the two wind
//! directions, a scenario's files read twice). A probe an earlier test already pins is named
//! here instead of tried again:
//!
//! | probe | test |
//! |---|---|
//! | wildcard puts from the Pi's certificate, denied and named | `two_hosts::wildcard_keys_the_routers_certificate_and_forged_sources_move_no_motor_and_are_reported` (network namespaces); on loopback `a_dollar_star_put_delete_get_queryable_and_liveliness_from_the_pis_certificate_are_denied_by_name` here |
//! | a wildcard or `$*` put never matches an exact allow | `hil-rigs/tests/acl_matching.rs`: `an_allow_on_an_exact_key_grants_no_wildcard_put_that_matches_it`; unsecured: `bad_input::a_put_on_a_wildcard_key_is_dropped_and_counted_by_the_topic_subscriber` |
//! | `$*` put, delete, get, queryable and liveliness token from the Pi's certificate | `a_dollar_star_put_delete_get_queryable_and_liveliness_from_the_pis_certificate_are_denied_by_name` |
//! | single-bit MCAP flips: every one a named error | `services/recorder/tests/damage.rs`: `every_flipped_bit_is_found_and_nothing_read_is_false` (all bits of two per byte, 35 000 flips); forged lengths: `services/recorder/tests/hostile_bytes.rs` |
//! | duplicates: two entries naming one run, a doubled run or shard in a merge | `scenarios/tests/files.rs`: `bad_scenarios_name_file_key_value_and_expectation`; `shards::merges_that_would_lose_or_double_runs_are_refused` |
//! | a FIFO or a device as a file a scenario names | `scenarios/tests/files.rs`: `a_missing_parameter_file_is_named_relative_to_the_scenario` |
//! | a FIFO as the scenario file itself | `a_fifo_as_the_scenario_file_is_refused_by_name_at_once` |
//! | certificate mix-ups (swapped keys, a foreign CA, the wrong name, empty or garbage PEM) | `rig_up::rig_check_names_the_certificate_file_that_cannot_serve` |
//! | a killed parent takes its children along | `rig_processes::the_children_die_with_a_killed_parent` |

use crate::common::*;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

use zenoh::Wait;

static NEXT: AtomicU32 = AtomicU32::new(0);

/// A bus rig name of its own.
fn rig_name(tag: &str) -> String {
    format!(
        "{tag}{}x{}",
        std::process::id(),
        NEXT.fetch_add(1, Ordering::Relaxed)
    )
}

/// The secured real-time rig of [`write_rig`] on loopback: QUIC on a free port of
/// 127.0.0.1 with mutual TLS and the access list; both sides up, the boat joined.
fn loopback(tag: &str) -> Secured {
    // The port must be free for UDP (QUIC) too, which `free_port` checks.
    Secured::up("127.0.0.1", free_port(), rig_name(tag), |_, args| {
        sailbench(args)
    })
}

/// A zenoh client session of this process at `ep` with the identity `who` of `certs`.
fn session(certs: &Path, ep: &str, who: &str) -> zenoh::Session {
    let tls = sailbench_rigs::zenoh_config::tls_json5(certs, who, true).expect("tls");
    let text = format!(
        r#"{{ mode: "client", connect: {{ endpoints: ["{ep}"], timeout_ms: 20000 }},
             scouting: {{ multicast: {{ enabled: false }} }},
             transport: {{ link: {{ tls: {tls} }} }} }}"#
    );
    let config = zenoh::Config::from_json5(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
    zenoh::open(config).wait().expect("a session")
}

/// The denial the PC's router printed for `who`: `<action> (ingress) on <key>`, where
/// `action` may be the end of zenoh's name for it (`Queryable` for both `Declare Queryable`
/// and the cached `Declare/Undeclare Queryable`).
fn denied(pc: &Live, who: &str, action: &str, key: &str) -> bool {
    let on = format!("{action} (ingress) on {key} ");
    pc.wait_line(
        &["rig: access denied:", who, "is unauthorized to", &on],
        Duration::from_secs(15),
    )
    .is_some()
}

#[test]
fn a_dollar_star_put_delete_get_queryable_and_liveliness_from_the_pis_certificate_are_denied_by_name(
) {
    let rig = loopback("probe");
    let key = |rest: &str| format!("sailbench/{}/{rest}", rig.rig);
    let pi = session(&rig.certs, &rig.ep, "pi");
    // 1. A put on a `$*` chunk that matches motor/cmd.
    let dollar = key("mo$*/cmd");
    // 2. A delete of the motor command (nothing may delete).
    let cmd = key("motor/cmd");
    // 3. A query on every key of the rig (the boat may ask for the run offer only).
    let every = key("**");
    // 4. A queryable on the run offer: the boat offering runs in the PC's place.
    let offer = key("_offer/run");
    // 5. A liveliness token of the PC's motor process: the boat claiming a PC process is up.
    let spoofed = "5p00f";
    let token_key = key(&format!("_link/motor/{spoofed}"));
    // Each tried until it is refused: a client's first messages can race the router's
    // routes, so one attempt may find nobody to refuse it.
    let _queryable = pi
        .declare_queryable(offer.as_str())
        .wait()
        .expect("queryable");
    let _token = pi
        .liveliness()
        .declare_token(token_key.as_str())
        .wait()
        .expect("token");
    let mut seen = [false; 3];
    for _ in 0..50 {
        pi.put(dollar.as_str(), "0.777").wait().expect("put");
        pi.delete(cmd.as_str()).wait().expect("delete");
        let replies = pi
            .get(every.as_str())
            .timeout(Duration::from_millis(200))
            .wait()
            .expect("get");
        while replies.recv().is_ok() {}
        seen = [
            denied_now(&rig.pc, "sailbench-pi", "Put", &dollar),
            denied_now(&rig.pc, "sailbench-pi", "Delete", &cmd),
            denied_now(&rig.pc, "sailbench-pi", "Query", &every),
        ];
        if seen.iter().all(|s| *s) {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let text = rig.pc.text();
    assert_eq!(
        seen, [true; 3],
        "put $*, delete, get: not all reported:\n{text}"
    );
    assert!(
        denied(&rig.pc, "sailbench-pi", "Queryable", &offer),
        "the spoofed queryable on {offer} was not reported:\n{text}"
    );
    assert!(
        denied(&rig.pc, "sailbench-pi", "Liveliness Token", &token_key),
        "the spoofed liveliness token {token_key} was not reported:\n{text}"
    );
    // And none of it reached the PC: its controller's identity sees no spoofed token.
    let pc = session(&rig.certs, &rig.ep, "pc");
    let tokens = pc
        .liveliness()
        .get(key("_link/**"))
        .timeout(Duration::from_secs(2))
        .wait()
        .expect("liveliness get");
    let mut live = Vec::new();
    while let Ok(r) = tokens.recv() {
        if let Ok(sample) = r.result() {
            live.push(sample.key_expr().to_string());
        }
    }
    assert!(
        live.iter().any(|k| k.contains("/_link/devices/")),
        "the boat's own token is seen: {live:?}"
    );
    assert!(
        !live.iter().any(|k| k.ends_with(spoofed)),
        "the spoofed token reached the PC: {live:?}"
    );
}

/// Whether the denial is printed already (no wait).
fn denied_now(pc: &Live, who: &str, action: &str, key: &str) -> bool {
    let on = format!("{action} (ingress) on {key} ");
    pc.lines.lock().unwrap().iter().any(|(_, l)| {
        l.contains("rig: access denied:")
            && l.contains(who)
            && l.contains("is unauthorized to")
            && l.contains(&on)
    })
}

#[test]
fn a_fifo_as_the_scenario_file_is_refused_by_name_at_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let fifo = dir.path().join("scenario.toml");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.expect("mkfifo").success());
    let f = fifo.display().to_string();
    let out_dir = dir.path().join("out").display().to_string();
    for args in [
        s(&["scenario", "check", &f]),
        s(&["campaign", &f, "--out", &out_dir, "--quiet"]),
    ] {
        // Nobody writes the FIFO: a reader that opened it would wait for ever.
        let out = run(&args, Duration::from_secs(60));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?}");
        assert!(
            err.contains(&f) && err.contains("a FIFO"),
            "{args:?}: {err}"
        );
    }
}

// The four things left alone before (issue 35, "What to build" 5).

/// Copies of the shipped parameter files and a scenario naming every one of them, in `dir`.
fn scenario_naming_every_file(dir: &Path) -> PathBuf {
    let physics = dir.join("physics");
    std::fs::create_dir_all(&physics).expect("dir");
    for (from, to) in [
        (
            "services/physics/params/boat.toml",
            physics.join("boat.toml"),
        ),
        (
            "services/physics/params/pool.toml",
            physics.join("pool.toml"),
        ),
        (
            "services/control/params/controller.toml",
            dir.join("controller.toml"),
        ),
        (
            "services/sensors/params/electrical.toml",
            dir.join("electrical.toml"),
        ),
        (
            "services/sensors/params/sensors.toml",
            dir.join("sensors.toml"),
        ),
        ("services/sensors/params/star.toml", dir.join("star.toml")),
        ("hil-rigs/maps/forward-force.csv", dir.join("map.csv")),
    ] {
        std::fs::copy(repo_path(from), &to).unwrap_or_else(|e| panic!("{from}: {e}"));
    }
    let f = dir.join("every-file.toml");
    std::fs::write(
        &f,
        "name = \"every-file\"\n[boat]\nphysics_dir = \"physics\"\ncontroller = \"controller.toml\"\n\
         force_map = \"map.csv\"\nelectrical = \"electrical.toml\"\nsensors = \"sensors.toml\"\n\
         star = \"star.toml\"\n[runs]\ntheta_deg = [40]\nloops = 1\n",
    )
    .expect("scenario");
    f
}

/// How many times each file was opened while `f` ran, from the kernel's inotify events.
fn opens_during(files: &[PathBuf], f: impl FnOnce()) -> Vec<usize> {
    // SAFETY: inotify_init1 takes flags only; the descriptor is closed below.
    let fd = unsafe { libc::inotify_init1(libc::IN_NONBLOCK | libc::IN_CLOEXEC) };
    assert!(
        fd >= 0,
        "inotify_init1: {}",
        std::io::Error::last_os_error()
    );
    let mut watches = Vec::new();
    for p in files {
        let c = std::ffi::CString::new(p.as_os_str().as_encoded_bytes()).expect("path");
        // SAFETY: a valid descriptor and a NUL-terminated path.
        let wd = unsafe { libc::inotify_add_watch(fd, c.as_ptr(), libc::IN_OPEN) };
        assert!(
            wd >= 0,
            "{}: {}",
            p.display(),
            std::io::Error::last_os_error()
        );
        watches.push(wd);
    }
    f();
    let mut counts = vec![0usize; files.len()];
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        // SAFETY: reads into a buffer of its length.
        let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
        if n <= 0 {
            break;
        }
        let mut at = 0usize;
        let head = std::mem::size_of::<libc::inotify_event>();
        while at + head <= n as usize {
            // SAFETY: the kernel wrote whole events; read_unaligned copes with the offset.
            let ev: libc::inotify_event =
                unsafe { std::ptr::read_unaligned(buf.as_ptr().add(at).cast()) };
            if ev.mask & libc::IN_OPEN != 0 {
                if let Some(i) = watches.iter().position(|w| *w == ev.wd) {
                    counts[i] += 1;
                }
            }
            at += head + ev.len as usize;
        }
    }
    // SAFETY: our own descriptor, closed once.
    unsafe { libc::close(fd) };
    counts
}

#[test]
fn a_campaign_reads_each_file_of_its_scenario_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = scenario_naming_every_file(dir.path());
    let mut files = vec![scenario.clone()];
    for f in [
        "physics/boat.toml",
        "physics/pool.toml",
        "controller.toml",
        "electrical.toml",
        "sensors.toml",
        "star.toml",
        "map.csv",
    ] {
        files.push(dir.path().join(f));
    }
    let counts = opens_during(&files, || {
        sailbench_scenarios::Campaign::load(&scenario).unwrap_or_else(|e| panic!("{e}"));
    });
    let names: Vec<String> = files
        .iter()
        .map(|p| p.strip_prefix(dir.path()).unwrap().display().to_string())
        .collect();
    let each: Vec<(String, usize)> = names.into_iter().zip(counts).collect();
    assert!(
        each.iter().all(|(_, n)| *n == 1),
        "opened other than once: {each:?}"
    );
}

#[test]
fn two_wind_directions_that_disagree_are_refused_naming_both_files() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scenario = scenario_naming_every_file(dir.path());
    let controller = dir.path().join("controller.toml");
    let text = std::fs::read_to_string(&controller).expect("controller");
    let line = "wind_from_deg = 0.0 ";
    assert!(text.contains(line), "the shipped controller sets {line}");
    std::fs::write(&controller, text.replacen(line, "wind_from_deg = 30.0 ", 1)).expect("write");
    let pool = dir.path().join("physics").join("pool.toml");
    let wants = |e: &str| {
        e.contains(&controller.display().to_string())
            && e.contains("course.wind_from_deg` = 30")
            && e.contains(&pool.display().to_string())
            && e.contains("wind.from_deg` = 0")
    };
    // A campaign's setup.
    let e = sailbench_scenarios::Campaign::load(&scenario)
        .expect_err("the controller's wind is not the pool's")
        .to_string();
    assert!(wants(&e), "{e}");
    // `sail`'s (and `rig up`'s, `node`'s) setup.
    let (c, phys) = (
        controller.display().to_string(),
        dir.path().join("physics").display().to_string(),
    );
    let cmd = sail_cmd("5", &["--controller", &c, "--physics", &phys]);
    let out = Guard::spawn(cmd).wait_output(Duration::from_secs(60));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(wants(&err), "{err}");
    // Both turned alike: a wind from 30 in both files is one wind.
    let pool_text = std::fs::read_to_string(&pool).expect("pool");
    let from = "from_deg = 0.0 ";
    assert!(pool_text.contains(from), "the shipped pool sets {from}");
    std::fs::write(&pool, pool_text.replacen(from, "from_deg = 30.0 ", 1)).expect("write");
    sailbench_scenarios::Campaign::load(&scenario).unwrap_or_else(|e| panic!("{e}"));
}

#[test]
fn a_campaign_on_a_secured_rig_prints_the_routers_denials_as_rig_up_does() {
    let dir = tempfile::tempdir().expect("tempdir");
    let certs = make_certs(dir.path(), "127.0.0.1");
    let ep = format!("quic/127.0.0.1:{}", free_port());
    let scenario = write_file(
        dir.path(),
        "small.toml",
        "name = \"small\"\n[runs]\ntheta_deg = [40]\nseeds = [1, 2]\nloops = 1\n[stop]\ntime_limit_s = 200\n[outputs]\nrecord = false\nseries = false\n",
    );
    let cert_dir = certs.display().to_string();
    let secured = |side: &[&str]| {
        let mut a = s(side);
        a.extend(s(&["--endpoint", &ep, "--certs", &cert_dir]));
        a
    };
    let pi = Live::spawn(sailbench(&secured(&[
        "rig",
        "up",
        "pi-emulated",
        "--side",
        "pi",
    ])));
    let out = dir.path().join("out").display().to_string();
    let sc = scenario.display().to_string();
    let mut pc = Live::spawn(sailbench(&secured(&[
        "campaign",
        &sc,
        "--rig",
        "pi-emulated",
        "--out",
        &out,
        "--quiet",
    ])));
    // While the campaign sails, the Pi's certificate tries to delete the motor command
    // (nothing may delete), again and again until the campaign ends: the router is up only
    // while a run is.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let attacker = {
        let (stop, certs, ep) = (stop.clone(), certs.clone(), ep.clone());
        std::thread::spawn(move || {
            let tls = sailbench_rigs::zenoh_config::tls_json5(&certs, "pi", true).expect("tls");
            let text = format!(
                r#"{{ mode: "client", connect: {{ endpoints: ["{ep}"], timeout_ms: 1000 }},
                     scouting: {{ multicast: {{ enabled: false }} }},
                     transport: {{ link: {{ tls: {tls} }} }} }}"#
            );
            let mut tries = 0u32;
            while !stop.load(Ordering::SeqCst) && tries < 3000 {
                tries += 1;
                let config = zenoh::Config::from_json5(&text).expect("config");
                let Ok(session) = zenoh::open(config).wait() else {
                    std::thread::sleep(Duration::from_millis(100));
                    continue;
                };
                while !stop.load(Ordering::SeqCst) && tries < 3000 {
                    tries += 1;
                    if session.delete("sailbench/pool/motor/cmd").wait().is_err() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(100));
                }
            }
        })
    };
    let status = pc.wait(Duration::from_secs(300));
    stop.store(true, Ordering::SeqCst);
    attacker.join().expect("attacker");
    assert!(
        status.is_some_and(|s| s.success()),
        "the campaign failed ({status:?}):\n{}\n--- pi:\n{}",
        pc.text(),
        pi.text()
    );
    let text = pc.text();
    assert!(
        text.lines()
            .any(|l| l.starts_with("rig: access denied: sailbench-pi (")
                && l.contains("Delete (ingress) on sailbench/pool/motor/cmd")),
        "the campaign did not print the router's denial:\n{text}"
    );
    assert!(
        text.contains("rig: access control denied"),
        "no summary of the denials:\n{text}"
    );
}

#[test]
fn topics_works_on_a_secured_rig_with_the_controllers_identity() {
    let rig = loopback("topics");
    let id = identity(rig.dir.path(), &rig.certs, "pc");
    let mut args = s(&["topics", "--json", "--window-s", "3"]);
    args.extend(client(&rig.rig, &rig.ep, &id));
    let out = run(&args, Duration::from_secs(60));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let rows: Vec<serde_json::Value> = stdout
        .lines()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("no JSON rows:\n{stdout}\n{stderr}"));
    let rate = |topic: &str| {
        rows.iter()
            .find(|r| r["topic"] == topic)
            .and_then(|r| r["messages"].as_u64())
            .unwrap_or_else(|| panic!("no row for {topic}: {rows:?}"))
    };
    // The motor controller on the PC commands, the devices on the Pi answer.
    assert!(rate("motor/cmd") > 0, "{rows:?}");
    assert!(rate("motor/state") > 0, "{rows:?}");
    // The router refused the tool nothing.
    let refused: Vec<String> = rig
        .pc
        .lines
        .lock()
        .unwrap()
        .iter()
        .filter(|(_, l)| l.contains("access denied") && l.contains("sailbench-pc"))
        .map(|(_, l)| l.clone())
        .collect();
    assert!(refused.is_empty(), "topics was refused: {refused:?}");
}
