//! How commands end: quietly when the reader of their output goes away (`| head -1`), and
//! `certs` never replaces files without being told to.

use crate::common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::*;

/// Runs sailbench with standard output into a pipe whose reader reads `lines` lines and
/// goes away (with 0 it is gone before the command starts, so its first write meets the
/// closed pipe); (exit code, standard error).
fn into_closed_pipe(args: &[&str], lines: usize) -> (Option<i32>, String) {
    let (reader, writer) = std::io::pipe().expect("pipe");
    let reader = (lines > 0).then_some(reader);
    let mut cmd = sailbench(&s(args));
    cmd.current_dir(repo_path("."))
        .stdout(writer)
        .stderr(Stdio::piped());
    let mut child = Guard(Some(cmd.spawn().expect("spawn sailbench")));
    // The parent's copy of the write end goes with the command.
    drop(cmd);
    if let Some(r) = reader {
        let mut r = BufReader::new(r);
        for _ in 0..lines {
            let mut line = String::new();
            r.read_line(&mut line).expect("a line");
        }
    }
    exit_and_stderr(&mut child, args)
}

/// Waits (at most a minute) for the command `args` of `child` to end; (exit code, standard
/// error).
fn exit_and_stderr(child: &mut Guard, args: &[&str]) -> (Option<i32>, String) {
    let c = child.0.as_mut().expect("child");
    let start = Instant::now();
    let status = loop {
        if let Some(st) = c.try_wait().expect("try_wait") {
            break st;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "{args:?} hangs");
        std::thread::sleep(Duration::from_millis(10));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(c.stderr.as_mut().expect("stderr"), &mut err).unwrap();
    (status.code(), err)
}

#[test]
fn a_closed_output_pipe_ends_the_command_quietly() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("run.mcap");
    sail_recording("5", &file);
    let file = file.to_str().unwrap();
    for args in [
        &["scenario", "schema"][..],
        &["log", "check", file][..],
        &["log", "check", file, "--json"][..],
    ] {
        // Closed before the first line: the write fails for sure; 141 is 128 + SIGPIPE,
        // what a shell shows for a tool that SIGPIPE ended.
        let (code, err) = into_closed_pipe(args, 0);
        assert_eq!(code, Some(141), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        // `| head -1`: the rest may or may not meet the closed pipe.
        let (code, err) = into_closed_pipe(args, 1);
        assert!(matches!(code, Some(0 | 141)), "{args:?}: {code:?} {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    // Still an error where one is due.
    let (code, err) = into_closed_pipe(&["log", "check", "/nonexistent/x.mcap"], 0);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("/nonexistent/x.mcap"), "{err}");
}

#[test]
fn certs_replaces_no_file_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let certs = |out: &Path, extra: &[&str]| {
        let out = out.display().to_string();
        let mut args = vec!["certs", "--out", &out];
        args.extend(extra);
        run(&s(&args), Duration::from_secs(60))
    };
    let read = |p: &Path| std::fs::read(p).unwrap();
    let out = dir.path().join("certs");
    let first = certs(&out, &[]);
    assert!(first.status.success(), "{first:?}");
    let (ca, pi_key) = (read(&out.join("ca.pem")), read(&out.join("pi-key.pem")));

    // Again into the same directory: refused, naming the file, nothing changed.
    let again = certs(&out, &[]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{err}");
    let ca_path = out.join("ca.pem").display().to_string();
    assert!(err.contains(&ca_path) && err.contains("--force"), "{err}");
    assert_eq!(read(&out.join("ca.pem")), ca);
    assert_eq!(read(&out.join("pi-key.pem")), pi_key);

    // Any one of the files is enough, and then none is written.
    let other = dir.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("pi-key.pem"), "keep").unwrap();
    let partial = certs(&other, &[]);
    let err = String::from_utf8_lossy(&partial.stderr);
    assert_eq!(partial.status.code(), Some(1), "{err}");
    assert!(
        err.contains(&other.join("pi-key.pem").display().to_string()),
        "{err}"
    );
    assert!(!other.join("ca.pem").exists());
    assert_eq!(read(&other.join("pi-key.pem")), b"keep");

    // --force replaces them all: a new CA and new keys.
    let forced = certs(&out, &["--force"]);
    assert!(forced.status.success(), "{forced:?}");
    assert_ne!(read(&out.join("ca.pem")), ca);
    assert_ne!(read(&out.join("pi-key.pem")), pi_key);
}

#[test]
fn a_full_standard_output_is_a_named_error_not_a_panic() {
    // /dev/full fails every write with ENOSPC, as a full disk does.
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full");
    let args = ["scenario", "schema"];
    let mut child = Guard(Some(
        sailbench(&s(&args))
            .current_dir(repo_path("."))
            .stdout(full)
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn sailbench"),
    ));
    let (code, err) = exit_and_stderr(&mut child, &args);
    let enospc = std::io::Error::from_raw_os_error(libc::ENOSPC).to_string();
    assert_eq!(code, Some(74), "{err}");
    assert_eq!(
        err.trim(),
        format!("sailbench: error: cannot write to standard output: {enospc}"),
        "one named line, no panic"
    );
}

#[test]
fn a_theta_outside_the_close_hauled_range_is_refused_by_every_flag_before_a_run() {
    // 0 and 90 were taken by `sail --theta` while the controller file and the scenario
    // refused them; the one range (geometry::theta) now rules every door.
    for (flag, value) in [
        ("--theta", "0"),
        ("--theta", "90"),
        ("--theta", "-5"),
        ("--theta", "NaN"),
        ("--node-theta", "90"),
    ] {
        let given = format!("{flag}={value}");
        let mut args = vec!["sail", &given, "--loops", "1", "--time-limit-s", "5"];
        if flag == "--node-theta" {
            // `sail` builds its setups at --theta; `--node-theta` is what a node reads.
            args = vec!["node", "physics", &given, "--timeout-s", "1"];
        }
        let out = run(&s(&args), Duration::from_secs(60));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was taken: {err}");
        assert!(
            err.contains(&format!("theta {}", value.parse::<f64>().unwrap()))
                && err.contains("expected a close-hauled angle in (0, 90) degrees"),
            "{args:?}: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
