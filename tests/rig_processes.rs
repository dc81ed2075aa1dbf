//! The fully emulated bench gives the same run record whether its eleven services share
//! one process, run as processes over iceoryx2, or as processes over zenoh.

use crate::common;

use std::time::Duration;

use common::*;

/// `sail` of one theta with the shipped controller and force map, then `extra`.
fn sail_args(theta: &str, extra: &[&str]) -> Vec<String> {
    let mut args = s(&["sail", "--theta", theta, "--json", "--controller"]);
    for (file, flag) in [
        ("services/control/params/controller.toml", "--force-map"),
        ("hil-rigs/maps/forward-force.csv", ""),
    ] {
        args.push(repo_path(file).display().to_string());
        if !flag.is_empty() {
            args.push(flag.into());
        }
    }
    args.extend(s(extra));
    args
}

fn sail(extra: &[String]) -> String {
    let mut args = sail_args("45", &["--loops", "1", "--seeds", "3"]);
    args.extend_from_slice(extra);
    let out = run_ok(&args, Duration::from_secs(180));
    String::from_utf8(out.stdout).expect("utf-8")
}

#[test]
fn run_record_is_identical_in_process_over_iceoryx2_and_over_zenoh() {
    let in_process = sail(&[]);
    let record: serde_json::Value = serde_json::from_str(in_process.trim()).expect("json");
    assert_eq!(record["finished"], true, "{record}");
    assert!(record["total_energy_j"].as_f64().expect("energy") > 0.0);

    let space = IoxSpace::new("rigproc");
    let iox = sail(&space.flags("bench"));
    assert_eq!(
        in_process, iox,
        "iceoryx2 processes differ from one process"
    );

    let mut z = s(&["--backend", "zenoh", "--rig", "bench", "--zenoh-port"]);
    z.push(free_port().to_string());
    let zen = sail(&z);
    assert_eq!(in_process, zen, "zenoh processes differ from one process");
}

/// The command line of every live process whose parent is `parent`, by pid (a zombie, dead
/// but not yet reaped, is left out).
pub(crate) fn children_of(parent: u32) -> Vec<(u32, Vec<String>)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").expect("/proc").flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: comm may hold spaces, so read after its last ')'.
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
            continue;
        };
        let mut fields = rest.split_whitespace();
        let state = fields.next().unwrap_or("?");
        let ppid: u32 = fields.next().and_then(|f| f.parse().ok()).unwrap_or(0);
        if ppid != parent || state == "Z" {
            continue;
        }
        let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
        let args = cmdline
            .split(|b| *b == 0)
            .filter(|a| !a.is_empty())
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        out.push((pid, args));
    }
    out
}

fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .ok()
        .and_then(|s| {
            s.rsplit_once(')')
                .map(|(_, r)| r.trim_start().starts_with('Z'))
        })
        .is_some_and(|zombie| !zombie)
}

/// A long run as one iceoryx2 process per service, started under a guard.
pub(crate) fn long_run_per_service(space: &IoxSpace) -> Guard {
    let mut args = sail_args("40", &["--loops", "500", "--time-limit-s", "100000"]);
    args.extend(space.flags("crash"));
    Guard::spawn(sailbench(&args))
}

/// Waits until the run's child `node <service>` runs and returns its pid.
fn child_running(parent: u32, service: &str) -> u32 {
    wait_for(Duration::from_secs(60), || {
        children_of(parent)
            .into_iter()
            .find(|(_, a)| {
                a.get(1).map(String::as_str) == Some("node")
                    && a.get(2).map(String::as_str) == Some(service)
            })
            .map(|(pid, _)| pid)
    })
    .unwrap_or_else(|| panic!("no child 'node {service}' of {parent} within 60 s"))
}

#[test]
fn a_child_killed_unasked_ends_the_run_at_once_naming_the_service() {
    let space = IoxSpace::new("crash");
    let guard = long_run_per_service(&space);
    let parent = guard.0.as_ref().expect("child").id();
    let victim = child_running(parent, "sail");
    // SAFETY: kill(2) with a pid and a signal number has no memory preconditions.
    assert_eq!(unsafe { libc::kill(victim as i32, libc::SIGKILL) }, 0);
    let out = guard.wait_output(Duration::from_secs(120));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the run went on: {stderr}");
    assert!(
        stderr.contains("process 'sail' crashed (killed by signal 9 (SIGKILL)); its service: sail"),
        "the failure does not name the process, how it died and its service: {stderr}"
    );
    // Seen at once, not after the clock gave up waiting for its step-done.
    assert!(!stderr.contains("timed out"), "{stderr}");
}

#[test]
fn the_children_die_with_a_killed_parent() {
    let space = IoxSpace::new("orphan");
    let mut guard = long_run_per_service(&space);
    let parent = guard.0.as_ref().expect("child").id();
    // The ten services, each in its own process (the report runs in the runner, with
    // the clock).
    let children: Vec<u32> = wait_for(Duration::from_secs(60), || {
        let c: Vec<u32> = children_of(parent).into_iter().map(|(p, _)| p).collect();
        (c.len() >= 10).then_some(c)
    })
    .expect("ten children within 60 s");
    let mut c = guard.0.take().expect("child");
    c.kill().expect("SIGKILL the parent");
    c.wait().expect("reap the parent");
    let left = wait_for(Duration::from_secs(30), || {
        let alive: Vec<u32> = children.iter().copied().filter(|p| alive(*p)).collect();
        alive.is_empty().then_some(())
    });
    let still: Vec<u32> = children.iter().copied().filter(|p| alive(*p)).collect();
    assert!(left.is_some(), "children outlived their parent: {still:?}");
}
