//! Helpers shared by the integration tests: isolated resources and bounded waits.
#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use sailbench_bus::{BackendKind, BusConfig, ZenohMode};

pub const BIN: &str = env!("CARGO_BIN_EXE_sailbench");

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A fresh iceoryx2 prefix and root directory, unique to this process and call.
pub struct IoxSpace {
    pub prefix: String,
    pub root: tempfile::TempDir,
}

impl IoxSpace {
    pub fn new(tag: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        Self {
            prefix: format!("t{}_{}_{}_", tag, std::process::id(), n),
            root: tempfile::tempdir().expect("tempdir"),
        }
    }

    pub fn config(&self, rig: &str) -> BusConfig {
        let mut c = BusConfig {
            backend: BackendKind::Iceoryx2,
            rig: rig.into(),
            ..BusConfig::default()
        };
        c.iceoryx2.prefix = self.prefix.clone();
        c.iceoryx2.root_path = Some(self.root.path().to_path_buf());
        c
    }

    pub fn flags(&self, rig: &str) -> Vec<String> {
        vec![
            "--backend".into(),
            "iceoryx2".into(),
            "--rig".into(),
            rig.into(),
            "--iox-prefix".into(),
            self.prefix.clone(),
            "--iox-root".into(),
            self.root.path().display().to_string(),
        ]
    }
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> u16 {
    // Below Linux's ephemeral range (32768-60999 by default), where outgoing connections
    // take their source ports: a port from `bind(0)` is in that range, and a connection of
    // another test running meanwhile could take it before the test's listener binds it
    // ("Address already in use"). Each test program starts at its own place, by its pid.
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    const FIRST: usize = 20_000;
    const SPAN: usize = 12_000;
    let start = std::process::id() as usize * 97;
    for _ in 0..SPAN {
        let port = (FIRST + (start + NEXT.fetch_add(1, Ordering::Relaxed)) % SPAN) as u16;
        let tcp = std::net::TcpListener::bind(("127.0.0.1", port));
        let udp = std::net::UdpSocket::bind(("127.0.0.1", port));
        if tcp.is_ok() && udp.is_ok() {
            return port;
        }
    }
    panic!("no free port in 127.0.0.1:{FIRST}-{}", FIRST + SPAN - 1)
}

/// zenoh config on loopback only: listen on `listen` and/or connect to `connect`.
pub fn zenoh_config(rig: &str, listen: Option<u16>, connect: Option<u16>) -> BusConfig {
    let mut c = BusConfig {
        backend: BackendKind::Zenoh,
        rig: rig.into(),
        ..BusConfig::default()
    };
    c.zenoh.mode = ZenohMode::Peer;
    c.zenoh.multicast_scouting = false;
    c.zenoh.listen = listen
        .map(|p| vec![format!("tcp/127.0.0.1:{p}")])
        .unwrap_or_default();
    c.zenoh.connect = connect
        .map(|p| vec![format!("tcp/127.0.0.1:{p}")])
        .unwrap_or_default();
    c
}

pub fn sailbench(args: &[String]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args).stdin(Stdio::null());
    c
}

/// `sailbench sail` at theta 40 for one loop or `limit_s`, from the repository root.
pub fn sail_cmd(limit_s: &str, extra: &[&str]) -> std::process::Command {
    let mut args = s(&[
        "sail",
        "--theta",
        "40",
        "--loops",
        "1",
        "--time-limit-s",
        limit_s,
    ]);
    args.extend(s(extra));
    let mut cmd = sailbench(&args);
    cmd.current_dir(repo_path("."));
    cmd
}

/// Records one `sail_cmd` run of `limit_s` to `path`; panics with its error output if it fails.
pub fn sail_recording(limit_s: &str, path: &Path) {
    let cmd = sail_cmd(limit_s, &["--record", path.to_str().expect("UTF-8 path")]);
    let out = Guard::spawn(cmd).wait_output(Duration::from_secs(120));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Kills the child when dropped, so a failing test leaves no process behind.
pub struct Guard(pub Option<Child>);

impl Guard {
    pub fn spawn(mut cmd: Command) -> Self {
        cmd.stdout(Stdio::piped()).stderr(Stdio::piped());
        Self(Some(cmd.spawn().expect("spawn sailbench")))
    }

    /// Waits for the child to exit within `timeout`; kills it and panics otherwise.
    pub fn wait_output(mut self, timeout: Duration) -> Output {
        let mut child = self.0.take().expect("child");
        let start = Instant::now();
        loop {
            match child.try_wait().expect("try_wait") {
                Some(_) => break,
                None if start.elapsed() > timeout => {
                    let _ = child.kill();
                    let out = collect(child);
                    panic!(
                        "sailbench did not finish within {timeout:?}\nstdout:\n{}\nstderr:\n{}",
                        String::from_utf8_lossy(&out.stdout),
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
                None => std::thread::sleep(Duration::from_millis(20)),
            }
        }
        collect(child)
    }
}

fn collect(mut child: Child) -> Output {
    let status = child.wait().expect("wait");
    let mut stdout = Vec::new();
    let mut stderr = Vec::new();
    if let Some(mut s) = child.stdout.take() {
        let _ = s.read_to_end(&mut stdout);
    }
    if let Some(mut s) = child.stderr.take() {
        let _ = s.read_to_end(&mut stderr);
    }
    Output {
        status,
        stdout,
        stderr,
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Runs sailbench to completion within `timeout`.
pub fn run(args: &[String], timeout: Duration) -> Output {
    Guard::spawn(sailbench(args)).wait_output(timeout)
}

pub fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

pub fn repo_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Polls `f` until it returns Some or `timeout` passes.
pub fn wait_for<T>(timeout: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let start = Instant::now();
    while start.elapsed() < timeout {
        if let Some(v) = f() {
            return Some(v);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    None
}
