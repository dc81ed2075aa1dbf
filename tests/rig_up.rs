//! Rig files and `rig up`'s supervision: every shipped rig file loads, a bad one is refused
//! with file, key and value named, a killed service is reported with its signal and
//! restarted per its policy, and SIGTERM stops the side and its children.

use crate::common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use common::*;
use sailbench_rigs::rig::Rig;

#[test]
fn every_shipped_rig_file_loads() {
    let dir = repo_path("hil-rigs/rigs");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("hil-rigs/rigs") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let rig = Rig::load(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(!rig.spec.services.is_empty());
            n += 1;
        }
    }
    for name in [
        "emulated",
        "hal-emulated",
        "local-processes",
        "local-processes-per-service",
        "pi-emulated",
        "pi-hil",
        "camera-real",
    ] {
        assert!(
            dir.join(format!("{name}.toml")).is_file(),
            "{name} is not shipped"
        );
    }
    assert!(n >= 4);
}

#[test]
fn rig_check_names_file_key_and_value() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("bad.toml");
    std::fs::write(
        &p,
        "name = \"bad\"\n[failsafe]\ncommand_timeout_ms = 99999\n[services.physics]\nside = \"pc\"\ntransport = \"in-process\"\n",
    )
    .expect("write");
    let out = run(
        &s(&["rig", "check", &p.display().to_string()]),
        Duration::from_secs(30),
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.toml")
            && err.contains("failsafe.command_timeout_ms")
            && err.contains("99999")
            && err.contains("expected 10 to 10000 ms"),
        "{err}"
    );
    // A shipped rig's name works from any directory.
    let ok = run(
        &s(&["rig", "check", "hal-emulated"]),
        Duration::from_secs(30),
    );
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

struct Lines(Arc<Mutex<Vec<String>>>);

impl Lines {
    fn find(&self, needle: &str, timeout: Duration) -> Option<String> {
        wait_for(timeout, || {
            self.0
                .lock()
                .unwrap()
                .iter()
                .find(|l| l.contains(needle))
                .cloned()
        })
    }
    fn text(&self) -> String {
        self.0.lock().unwrap().join("\n")
    }
}

fn pid_of(line: &str) -> i32 {
    line.rsplit("pid ")
        .next()
        .and_then(|r| r.trim_end_matches(')').parse().ok())
        .unwrap_or_else(|| panic!("no pid in {line:?}"))
}

fn kill(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a process this test's rig started.
    unsafe {
        libc::kill(pid, sig);
    }
}

#[test]
fn a_killed_service_is_reported_restarted_and_sigterm_stops_the_side() {
    let space = IoxSpace::new("rigup");
    let dir = tempfile::tempdir().expect("tempdir");
    let rig = dir.path().join("rt.toml");
    // The emulated bench in real time, one process per service; physics restarts once.
    let mut text = String::from("name = \"rt\"\nclock = \"realtime\"\n[services.physics]\nside = \"pc\"\ntransport = \"iceoryx2\"\nrestart = \"on-failure\"\nmax_restarts = 1\n");
    for n in [
        "actuators",
        "compass",
        "star",
        "power-module",
        "course",
        "rudder",
        "sail",
        "motor",
        "power",
        "report",
    ] {
        text.push_str(&format!(
            "[services.{n}]\nside = \"pc\"\ntransport = \"iceoryx2\"\n"
        ));
    }
    std::fs::write(&rig, text).expect("rig");
    let mut cmd = sailbench(&s(&[
        "rig",
        "up",
        &rig.display().to_string(),
        "--duration-s",
        "120",
        "--iox-prefix",
        &space.prefix,
        "--iox-root",
        &space.root.path().display().to_string(),
    ]));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"));
    cmd.stdout(Stdio::piped()).stderr(Stdio::inherit());
    let mut guard = Guard(Some(cmd.spawn().expect("rig up")));
    let child = guard.0.as_mut().expect("child");
    let out = child.stdout.take().expect("stdout");
    let lines = Lines(Arc::new(Mutex::new(Vec::new())));
    let sink = Arc::clone(&lines.0);
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            sink.lock().unwrap().push(l);
        }
    });
    let started = lines
        .find("started 'physics'", Duration::from_secs(30))
        .unwrap_or_else(|| panic!("no start:\n{}", lines.text()));
    let compass = pid_of(
        &lines
            .find("started 'compass'", Duration::from_secs(30))
            .expect("compass"),
    );
    lines
        .find("rig: t = ", Duration::from_secs(30))
        .unwrap_or_else(|| panic!("the clock does not run:\n{}", lines.text()));
    kill(pid_of(&started), libc::SIGKILL);
    let restarted = lines
        .find("restart 1 of 1", Duration::from_secs(30))
        .unwrap_or_else(|| panic!("no restart:\n{}", lines.text()));
    assert!(
        restarted.contains("'physics' crashed (killed by signal 9 (SIGKILL))"),
        "{restarted}"
    );
    // SIGTERM: rig up stops its children and ends.
    let rig_pid = i32::try_from(guard.0.as_ref().expect("child").id()).expect("pid");
    kill(rig_pid, libc::SIGTERM);
    let status = wait_for(Duration::from_secs(30), || {
        guard.0.as_mut().expect("child").try_wait().ok().flatten()
    });
    assert!(status.is_some(), "rig up did not stop:\n{}", lines.text());
    // Its compass child is gone too (kill with signal 0 probes the pid).
    let gone = wait_for(Duration::from_secs(10), || {
        // SAFETY: probing a pid with signal 0 sends nothing.
        (unsafe { libc::kill(compass, 0) } != 0).then_some(())
    });
    assert!(gone.is_some(), "a child outlived rig up:\n{}", lines.text());
}

#[test]
fn local_processes_rig_gives_the_record_of_sail() {
    let space = IoxSpace::new("riglp");
    let mut args = s(&[
        "rig",
        "up",
        "local-processes",
        "--json",
        "--node-theta",
        "45",
        "--loops",
        "1",
        "--seed",
        "3",
        "--iox-prefix",
        &space.prefix,
        "--iox-root",
        &space.root.path().display().to_string(),
    ]);
    args.extend(s(&["--bus-rig", "riglp"]));
    let mut cmd = sailbench(&args);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"));
    let out = Guard::spawn(cmd).wait_output(Duration::from_secs(180));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let rig = text.lines().last().expect("record").to_string();
    let mut cmd = sailbench(&s(&[
        "sail", "--theta", "45", "--loops", "1", "--seeds", "3", "--json",
    ]));
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"));
    let sail = Guard::spawn(cmd).wait_output(Duration::from_secs(60));
    assert!(sail.status.success());
    assert_eq!(rig, String::from_utf8(sail.stdout).expect("utf-8").trim());
}

#[test]
fn rig_check_names_the_certificate_file_that_cannot_serve() {
    let dir = tempfile::tempdir().expect("tempdir");
    let make = |name: &str| {
        let out = dir.path().join(name);
        let o = run(
            &s(&["certs", "--out", &out.display().to_string()]),
            Duration::from_secs(30),
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    };
    let good = make("good");
    let other = make("other");
    let check = |certs: &Path, side: Option<&str>| {
        let c = certs.display().to_string();
        let args = match side {
            None => s(&["rig", "check", "pi-emulated", "--certs", &c]),
            Some(side) => s(&[
                "rig",
                "up",
                "pi-emulated",
                "--side",
                side,
                "--certs",
                &c,
                "--timeout-s",
                "5",
            ]),
        };
        let out = run(&args, Duration::from_secs(60));
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (ok, err) = check(&good, None);
    assert!(
        ok,
        "a whole directory of `sailbench certs` is refused: {err}"
    );

    // A variant of the good directory: `f` changes its files.
    let mut n = 0;
    let mut variant = |f: &dyn Fn(&Path)| {
        n += 1;
        let d = dir.path().join(format!("v{n}"));
        std::fs::create_dir(&d).expect("dir");
        for e in std::fs::read_dir(&good).expect("good") {
            let p = e.expect("entry").path();
            std::fs::copy(&p, d.join(p.file_name().expect("name"))).expect("copy");
        }
        f(&d);
        d
    };
    let only_ca = variant(&|d| {
        for f in ["pc", "pi", "router"] {
            std::fs::remove_file(d.join(format!("{f}.pem"))).expect("rm");
            std::fs::remove_file(d.join(format!("{f}-key.pem"))).expect("rm");
        }
    });
    let empty = variant(&|d| std::fs::write(d.join("pc.pem"), "").expect("write"));
    let garbage = variant(&|d| std::fs::write(d.join("pi-key.pem"), "not a key\n").expect("write"));
    let swapped = variant(&|d| {
        std::fs::copy(d.join("pi-key.pem"), d.join("pc-key.pem")).expect("copy");
    });
    let foreign_ca = variant(&|d| {
        std::fs::copy(other.join("pi.pem"), d.join("pi.pem")).expect("copy");
        std::fs::copy(other.join("pi-key.pem"), d.join("pi-key.pem")).expect("copy");
    });
    let wrong_cn = variant(&|d| {
        std::fs::copy(d.join("router.pem"), d.join("pi.pem")).expect("copy");
        std::fs::copy(d.join("router-key.pem"), d.join("pi-key.pem")).expect("copy");
    });
    let ca_garbage = variant(&|d| {
        std::fs::write(
            d.join("ca.pem"),
            "-----BEGIN CERTIFICATE-----\nAAAA\n-----END CERTIFICATE-----\n",
        )
        .expect("write")
    });
    let p = |d: &Path, f: &str| d.join(f).display().to_string();
    for (d, file, what) in [
        (
            &only_ca,
            only_ca.display().to_string(),
            "pc.pem and pc-key.pem",
        ),
        (&empty, p(&empty, "pc.pem"), "a PEM certificate"),
        (&garbage, p(&garbage, "pi-key.pem"), "a PEM private key"),
        (&swapped, p(&swapped, "pc-key.pem"), "the private key of"),
        (&foreign_ca, p(&foreign_ca, "pi.pem"), "signed by the CA"),
        (
            &wrong_cn,
            p(&wrong_cn, "pi.pem"),
            "the common name sailbench-pi",
        ),
        (&ca_garbage, p(&ca_garbage, "ca.pem"), "certificate"),
    ] {
        let (ok, err) = check(d, None);
        assert!(!ok, "rig check accepted {file}");
        assert!(
            err.contains(&format!("{file}: expected")) && err.contains(what),
            "rig check on {file}: {err}"
        );
    }
    // `rig up` refuses before zenoh reads a file: the Pi side needs pi.pem, the PC side
    // router.pem and pc.pem.
    let (ok, err) = check(&only_ca, Some("pi"));
    assert!(!ok && err.contains(&p(&only_ca, "pi.pem")), "{err}");
    let (ok, err) = check(&empty, Some("pc"));
    assert!(!ok && err.contains(&p(&empty, "pc.pem")), "{err}");
}
