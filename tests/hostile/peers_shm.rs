//! Hostile inputs: peers_shm (see tests/hostile/mod.rs).
//!
//! A peer that dies and a run that is stopped:
//!
//! - the Pi's device process SIGKILLed mid-run (lockstep over zenoh on loopback): the PC
//!   says `lost peer 'devices'` and fails the run naming it, instead of waiting its whole
//!   step timeout (`a_pi_process_killed_mid_run_is_a_lost_peer_named_by_the_pc`);
//! - a join that does not come names who is missing
//!   (`a_join_timeout_names_the_pi_process_that_never_came`);
//! - SIGTERM or SIGINT of `sail --backend iceoryx2` leaves no shared memory and no file of
//!   its prefix (`a_stopped_iceoryx2_sail_leaves_no_shared_memory_or_files`).

use crate::common::*;
use crate::rig_processes::{children_of, long_run_per_service};

use std::path::{Path, PathBuf};
use std::time::Duration;

/// A two-machine lockstep rig on loopback without TLS: every service on the PC but the
/// devices, which are the Pi's; the PC's `rig up` is the router at `tcp/127.0.0.1:<port>`.
fn write_lockstep_rig(dir: &Path, port: u16, rig: &str) -> PathBuf {
    let mut text = format!(
        "name = \"lost\"\nbus_rig = \"{rig}\"\nclock = \"lockstep\"\n\
         [zenoh]\ntopology = \"router\"\nendpoint = \"tcp/127.0.0.1:{port}\"\nlease_ms = 1000\n"
    );
    for s in [
        "physics", "star", "course", "rudder", "sail", "motor", "power", "report",
    ] {
        text.push_str(&format!(
            "[services.{s}]\nside = \"pc\"\ntransport = \"zenoh\"\n"
        ));
    }
    text.push_str(
        "[services.devices]\nside = \"pi\"\nimpl = \"emulated\"\ntransport = \"zenoh\"\n",
    );
    let path = dir.join(format!("lost{port}.toml"));
    std::fs::write(&path, text).expect("rig file");
    path
}

/// `sailbench args` with its standard error in its standard output, one stream of lines.
fn merged(args: &[String]) -> std::process::Command {
    let mut cmd = std::process::Command::new("sh");
    cmd.args(["-c", "exec \"$0\" \"$@\" 2>&1", BIN])
        .args(args)
        .stdin(std::process::Stdio::null());
    cmd
}

/// The PC side of the rig in `dir` sailing one long run (its output and errors in one
/// stream), bus rig `<tag><port>`, listening on a free port (another one when the port was taken meanwhile); the
/// step timeout is `timeout_s`. Returns the PC, once it has started its processes (its
/// router listens then), and its rig file.
fn pc_side(dir: &Path, tag: &str, timeout_s: &str) -> (Live, PathBuf) {
    let mut last = String::new();
    for _ in 0..10 {
        let port = free_port();
        // The port is this test's own: so is a bus rig named by it.
        let file = write_lockstep_rig(dir, port, &format!("{tag}{port}"));
        let f = file.display().to_string();
        let mut pc = Live::spawn(merged(&s(&[
            "rig",
            "up",
            &f,
            "--side",
            "pc",
            "--node-theta",
            "45",
            "--loops",
            "500",
            "--time-limit-s",
            "100000",
            "--timeout-s",
            timeout_s,
        ])));
        if pc
            .wait_line(&["rig: started 'physics'"], Duration::from_secs(60))
            .is_some()
        {
            return (pc, file);
        }
        let _ = pc.wait(Duration::from_secs(10));
        last = pc.text();
        assert!(
            last.contains("Address already in use"),
            "the PC side did not start:\n{last}"
        );
    }
    panic!("the PC side listened on no free port of 10: {last}");
}

fn kill(pid: u32, signal: i32) {
    // SAFETY: kill(2) with a pid and a signal number has no memory preconditions.
    assert_eq!(unsafe { libc::kill(pid as i32, signal) }, 0, "kill {pid}");
}

#[test]
fn a_pi_process_killed_mid_run_is_a_lost_peer_named_by_the_pc() {
    let dir = tempfile::tempdir().expect("tempdir");
    // A step timeout far longer than every wait below: a PC that waits for it fails here.
    let (mut pc, file) = pc_side(dir.path(), "lost", "600");
    let f = file.display().to_string();
    let pi = Live::spawn(sailbench(&s(&["rig", "up", &f, "--side", "pi"])));
    let started = pi
        .wait_line(&["rig: started 'devices' (pid"], Duration::from_secs(60))
        .unwrap_or_else(|| panic!("the Pi started no devices:\n{}", pi.text()));
    // Mid-run: every participant joined and the run steps.
    assert!(
        pc.wait_line(
            &["rig: every participant joined, the run steps"],
            Duration::from_secs(60)
        )
        .is_some(),
        "the run did not start:\n{}\n--- pi:\n{}",
        pc.text(),
        pi.text()
    );
    let pid: u32 = started
        .1
        .rsplit_once("(pid ")
        .and_then(|(_, p)| p.trim_end_matches(')').parse().ok())
        .unwrap_or_else(|| panic!("no pid in {:?}", started.1));
    kill(pid, libc::SIGKILL);
    let lost = pc.wait_line(&["rig: lost peer 'devices'"], Duration::from_secs(60));
    let status = pc.wait(Duration::from_secs(60));
    let err = pc.text();
    assert!(
        lost.is_some(),
        "the PC did not report the lost peer:\n{err}\n--- pi:\n{}",
        pi.text()
    );
    assert!(
        status.is_some_and(|s| !s.success()),
        "the PC's run did not fail ({status:?}):\n{err}"
    );
    assert!(
        err.contains("lost peer 'devices' (services devices)"),
        "the failure does not name the lost peer:\n{err}"
    );
    assert!(!err.contains("timed out"), "{err}");
    // The Pi saw its child die at once, as before.
    assert!(
        pi.wait_line(
            &["process 'devices' crashed (killed by signal 9 (SIGKILL)); its service: devices"],
            Duration::from_secs(30)
        )
        .is_some(),
        "{}",
        pi.text()
    );
}

#[test]
fn a_join_timeout_names_the_pi_process_that_never_came() {
    let dir = tempfile::tempdir().expect("tempdir");
    // No Pi side at all: the devices never join (the PC's own may be slow to, on a busy
    // machine: they are named too, then).
    let (mut pc, _) = pc_side(dir.path(), "nojoin", "15");
    let status = pc.wait(Duration::from_secs(90));
    let err = pc.text();
    assert!(status.is_some_and(|s| !s.success()), "({status:?}):\n{err}");
    let missing = err
        .lines()
        .find_map(|l| l.split_once("participants to join ("))
        .and_then(|(_, rest)| rest.split_once("missing "))
        .map(|(_, names)| names.to_string())
        .unwrap_or_else(|| panic!("no join timeout naming who is missing:\n{err}"));
    assert!(missing.contains("'devices'"), "{missing}");
}

/// Every file under `dir`, however deep.
fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// `sail --backend iceoryx2`, one process per service, stopped by `signal` once it runs:
/// it ends within a bounded wait and leaves nothing of its prefix behind.
fn stopped_sail_leaves_nothing(signal: i32) {
    let space = IoxSpace::new("stopped");
    let guard = long_run_per_service(&space);
    let parent = guard.0.as_ref().expect("child").id();
    // Running: its ten service processes are up and have made their shared memory.
    let running = wait_for(Duration::from_secs(60), || {
        (children_of(parent).len() >= 10 && !space.shm_files("").is_empty()).then_some(())
    });
    assert!(running.is_some(), "the run did not start");
    let during = (
        space.shm_files("").len(),
        files_under(space.root.path()).len(),
    );
    kill(parent, signal);
    let out = guard.wait_output(Duration::from_secs(60));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("stopping (signal"), "{stderr}");
    let shm = space.shm_files("");
    let files = files_under(space.root.path());
    eprintln!(
        "signal {signal}: {} segments and {} files while running, {} and {} after",
        during.0,
        during.1,
        shm.len(),
        files.len()
    );
    // What may stay is iceoryx2's domain-wide node counter, one 16-byte segment per prefix
    // (`iceoryx2` 0.10 `node/global_management_segment.rs`: persistent storage opened with
    // no owner, so that node ids stay unique across processes and runs; removing it is safe
    // only when no other process uses the domain, which a run cannot know). It does not
    // grow: the next run with the prefix opens the same one. Everything of the run is gone.
    let left: Vec<_> = shm
        .iter()
        .filter(|p| !is_domain_node_counter(p, &space.prefix))
        .collect();
    assert!(
        left.is_empty(),
        "signal {signal}: {} shared-memory files of the run left: {left:?}\n{stderr}",
        left.len()
    );
    assert!(shm.len() <= 1, "signal {signal}: {shm:?}");
    assert!(
        files.is_empty(),
        "signal {signal}: {} iceoryx2 files left in its root: {files:?}\n{stderr}",
        files.len()
    );
}

/// Whether `path` is iceoryx2's node counter of the domain `prefix`:
/// `<prefix><hash>_node.<major>_<minor>_<patch>.global_mgmt`, a few bytes (16 seen).
fn is_domain_node_counter(path: &std::path::Path, prefix: &str) -> bool {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let small = std::fs::metadata(path).is_ok_and(|m| m.len() <= 4096);
    small && name.starts_with(prefix) && name.ends_with(".global_mgmt") && name.contains("_node.")
}

#[test]
fn a_stopped_iceoryx2_sail_leaves_no_shared_memory_or_files() {
    stopped_sail_leaves_nothing(libc::SIGTERM);
    stopped_sail_leaves_nothing(libc::SIGINT);
}
