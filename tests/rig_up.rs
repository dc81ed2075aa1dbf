//! Rig files and `rig up`'s supervision: every shipped rig file loads, a bad one is refused
//! with file, key and value named, a killed service is reported with its signal and
//! restarted per its policy, and SIGTERM stops the side and its children.

use crate::common;

use std::path::Path;
use std::time::Duration;

use common::*;
use sailbench_rigs::rig::Rig;

#[test]
fn every_shipped_rig_file_loads() {
    let dir = repo_path("hil-rigs/rigs");
    let files = shipped_toml_files("hil-rigs/rigs");
    for path in &files {
        let rig = Rig::load(path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!rig.spec.services.is_empty());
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
    assert!(files.len() >= 4);
}

#[test]
fn rig_check_names_file_key_and_value() {
    let (_dir, p) = temp_file(
        "bad.toml",
        "name = \"bad\"\n[failsafe]\ncommand_timeout_ms = 99999\n[services.physics]\nside = \"pc\"\ntransport = \"in-process\"\n",
    );
    run_refused(
        &s(&["rig", "check", &p.display().to_string()]),
        Duration::from_secs(30),
        &[
            "bad.toml",
            "failsafe.command_timeout_ms",
            "99999",
            "expected 10 to 10000 ms",
        ],
    );
    // A shipped rig's name works from any directory.
    run_ok(
        &s(&["rig", "check", "hal-emulated"]),
        Duration::from_secs(30),
    );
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
    let mut text = String::from("name = \"rt\"\nclock = \"realtime\"\n");
    for n in BENCH_SERVICES {
        text.push_str(&format!(
            "[services.{n}]\nside = \"pc\"\ntransport = \"iceoryx2\"\n"
        ));
        if n == "physics" {
            text.push_str("restart = \"on-failure\"\nmax_restarts = 1\n");
        }
    }
    std::fs::write(&rig, text).expect("rig");
    let mut args = s(&[
        "rig",
        "up",
        &rig.display().to_string(),
        "--duration-s",
        "120",
    ]);
    args.extend(space.space_flags());
    let mut lines = Live::spawn(sailbench(&args));
    let find = |needle: &str| {
        lines
            .wait_line(&[needle], Duration::from_secs(30))
            .map(|(_, l)| l)
    };
    let started =
        find("started 'physics'").unwrap_or_else(|| panic!("no start:\n{}", lines.text()));
    let compass = pid_of(&find("started 'compass'").expect("compass"));
    find("rig: t = ").unwrap_or_else(|| panic!("the clock does not run:\n{}", lines.text()));
    kill(pid_of(&started), libc::SIGKILL);
    let restarted =
        find("restart 1 of 1").unwrap_or_else(|| panic!("no restart:\n{}", lines.text()));
    assert!(
        restarted.contains("'physics' crashed (killed by signal 9 (SIGKILL))"),
        "{restarted}"
    );
    // SIGTERM: rig up stops its children and ends.
    let rig_pid = i32::try_from(lines.id().expect("child")).expect("pid");
    kill(rig_pid, libc::SIGTERM);
    let status = lines.wait(Duration::from_secs(30));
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
    let mut args = s(&["rig", "up", "local-processes", "--json"]);
    args.extend(s(&RECORD_RUN));
    args.extend(space.space_flags());
    args.extend(s(&["--bus-rig", "riglp"]));
    let out = run_ok(&args, Duration::from_secs(180));
    let text = String::from_utf8(out.stdout).expect("utf-8");
    let rig = text.lines().last().expect("record").to_string();
    let sail = run_ok(
        &s(&[
            "sail", "--theta", "45", "--loops", "1", "--seeds", "3", "--json",
        ]),
        Duration::from_secs(60),
    );
    assert_eq!(rig, String::from_utf8(sail.stdout).expect("utf-8").trim());
}

#[test]
fn rig_check_names_the_certificate_file_that_cannot_serve() {
    let dir = tempfile::tempdir().expect("tempdir");
    let make = |name: &str| {
        let out = dir.path().join(name);
        run_ok(
            &s(&["certs", "--out", &out.display().to_string()]),
            Duration::from_secs(30),
        );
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
