//! Helpers shared by the integration tests: isolated resources and bounded waits.
#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicU32, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use sailbench_bus::{BackendKind, BusConfig, ZenohMode};

pub const BIN: &str = env!("CARGO_BIN_EXE_sailbench");

static COUNTER: AtomicU32 = AtomicU32::new(0);

/// A test whose real part cannot run here: under CI (`CI` set, as `.ci/run` does) that is a
/// failure with the reason, since CI's machine is set up to run everything; elsewhere the
/// test prints a visible `SKIPPED: <reason>` line and returns without claiming anything.
/// The line goes to the process's stderr directly, not through `eprintln!`, which the test
/// harness captures and shows only for failing tests.
pub fn skip(reason: &str) {
    if std::env::var_os("CI").is_some() {
        panic!("cannot run under CI: {reason}");
    }
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "SKIPPED: {reason}");
}

/// Whether this process runs as root (namespaces, Slurm's daemons).
pub fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { libc::geteuid() == 0 }
}

/// A fresh iceoryx2 prefix and root directory, unique to this process and call.
pub struct IoxSpace {
    pub prefix: String,
    pub root: tempfile::TempDir,
}

impl Drop for IoxSpace {
    /// Removes the shared memory of the prefix, which outlives the processes that made it
    /// (the root directory goes with its `TempDir`); unlinking leaves a process that still
    /// maps a segment unharmed.
    fn drop(&mut self) {
        for f in self.shm_files("") {
            let _ = std::fs::remove_file(f);
        }
    }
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

    /// The shared-memory files of the prefix whose names end with `suffix`.
    pub fn shm_files(&self, suffix: &str) -> Vec<PathBuf> {
        let Ok(dir) = std::fs::read_dir("/dev/shm") else {
            return Vec::new();
        };
        dir.flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with(&self.prefix) && n.ends_with(suffix))
            })
            .collect()
    }

    /// The bus flags of rig `rig` on iceoryx2 in this space.
    pub fn flags(&self, rig: &str) -> Vec<String> {
        let mut f = s(&["--backend", "iceoryx2", "--rig", rig]);
        f.extend(self.space_flags());
        f
    }

    /// `--iox-prefix` and `--iox-root` of this space (for a rig file that names its backend).
    pub fn space_flags(&self) -> Vec<String> {
        vec![
            "--iox-prefix".into(),
            self.prefix.clone(),
            "--iox-root".into(),
            self.root.path().display().to_string(),
        ]
    }
}

/// A TCP port on 127.0.0.1 that was free a moment ago.
pub fn free_port() -> u16 {
    // Outside the kernel's ephemeral range, where outgoing connections and `bind(0)` take
    // their ports: a port from that range can be taken by a connection of another test
    // running meanwhile before the test's listener binds it ("Address already in use").
    // The range is read from the kernel, not assumed: a machine may widen it. Each test
    // program starts at its own place in the window, by its pid.
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let (first, span) = *PORT_WINDOW;
    let start = std::process::id() as usize * 97;
    for _ in 0..span {
        let port = (first + (start + NEXT.fetch_add(1, Ordering::Relaxed)) % span) as u16;
        let tcp = std::net::TcpListener::bind(("127.0.0.1", port));
        let udp = std::net::UdpSocket::bind(("127.0.0.1", port));
        if tcp.is_ok() && udp.is_ok() {
            return port;
        }
    }
    panic!("no free port in 127.0.0.1:{first}-{}", first + span - 1)
}

/// The first port and the length of the widest window of unprivileged ports outside the
/// kernel's ephemeral range.
static PORT_WINDOW: std::sync::LazyLock<(usize, usize)> = std::sync::LazyLock::new(|| {
    const FILE: &str = "/proc/sys/net/ipv4/ip_local_port_range";
    // Linux's default when the file cannot be read.
    let (lo, hi) = std::fs::read_to_string(FILE)
        .ok()
        .and_then(|t| {
            let mut it = t.split_whitespace().map(|v| v.parse::<usize>().ok());
            Some((it.next()??, it.next()??))
        })
        .unwrap_or((32_768, 60_999));
    port_window(lo, hi)
});

/// The widest window of ports in 10000-65535 (or, failing that, 1024-65535) outside the
/// ephemeral range `lo..=hi`; the whole unprivileged range when the ephemeral range leaves
/// fewer than 1000 ports.
pub fn port_window(lo: usize, hi: usize) -> (usize, usize) {
    const MIN: usize = 1_000;
    for floor in [10_000, 1_024] {
        let below = (floor, lo.saturating_sub(floor));
        let above = (hi + 1, 65_536usize.saturating_sub(hi + 1));
        let best = if below.1 >= above.1 { below } else { above };
        if best.1 >= MIN {
            return best;
        }
    }
    eprintln!(
        "the ephemeral port range {lo}-{hi} leaves no window for test ports; \
         a listener may race an outgoing connection"
    );
    (1_024, 65_536 - 1_024)
}

/// Opens a bus whose zenoh config `cfg(port)` listens on `port`, trying another free port
/// when something took the one picked between the check and the bind; returns the bus
/// and the port it listens on.
pub fn open_listening(cfg: impl Fn(u16) -> BusConfig, process: &str) -> (sailbench_bus::Bus, u16) {
    const TRIES: usize = 10;
    let mut last = String::new();
    for _ in 0..TRIES {
        let port = free_port();
        match sailbench_bus::Bus::open(&cfg(port), process) {
            Ok(bus) => return (bus, port),
            Err(e) if e.to_string().contains("Address already in use") => last = e.to_string(),
            Err(e) => panic!("{process}: {e}"),
        }
    }
    panic!("{process}: no port of {TRIES} could be bound: {last}")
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

/// Two zenoh buses of rig `rig` on loopback: `rx` listening, `tx` connected to it.
pub fn zenoh_pair(rig: &str) -> (sailbench_bus::Bus, sailbench_bus::Bus) {
    let (rx, port) = open_listening(|p| zenoh_config(rig, Some(p), None), "rx");
    let tx = sailbench_bus::Bus::open(&zenoh_config(rig, None, Some(port)), "tx").expect("tx");
    (rx, tx)
}

/// Calls `publish(k)` for k = 1, 2, ... every `pace` until `heard` gives a message or
/// `timeout` passes: a link that is still joining loses what is sent before it is up.
pub fn publish_until_heard<T, R, E>(
    timeout: Duration,
    pace: Duration,
    mut publish: impl FnMut(u64) -> Result<R, E>,
    mut heard: impl FnMut() -> Option<T>,
) -> Option<T> {
    let mut k = 0u64;
    wait_for(timeout, || {
        k += 1;
        publish(k).ok()?;
        std::thread::sleep(pace);
        heard()
    })
}

/// `sailbench args`, from the repository root (where the rig, parameter and map files
/// that commands name by relative path are).
pub fn sailbench(args: &[String]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args)
        .stdin(Stdio::null())
        .current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// `out` of a command that must have succeeded: panics with its status and error output
/// otherwise.
pub fn succeeded(out: Output) -> Output {
    assert!(
        out.status.success(),
        "the command failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs sailbench to completion within `timeout` and asserts it succeeded (naming the
/// command and its error output otherwise).
pub fn run_ok(args: &[String], timeout: Duration) -> Output {
    let out = run(args, timeout);
    assert!(
        out.status.success(),
        "sailbench {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Runs sailbench to completion within `timeout`, asserts it failed, and returns its
/// error output.
pub fn run_fails(args: &[String], timeout: Duration) -> String {
    let out = run(args, timeout);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "sailbench {}: {err}", args.join(" "));
    err
}

/// Asserts that the error output `err` names every one of `names`.
pub fn assert_names(err: &str, names: &[&str]) {
    for n in names {
        assert!(err.contains(n), "{n:?} is not named in: {err}");
    }
}

/// `run_fails`, then `assert_names`: a refusal that names each of `names`.
pub fn run_refused(args: &[String], timeout: Duration, names: &[&str]) -> String {
    let err = run_fails(args, timeout);
    assert_names(&err, names);
    err
}

/// The JSON values of the lines of `text` that are JSON (a command's `--json` output).
pub fn json_lines(text: &[u8]) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(text)
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// The text of file `p`; panics naming it when it cannot be read.
pub fn read_text(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Writes `text` to `dir/name` and returns its path.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    p
}

/// A fresh temporary directory holding the file `name` with `text`, and that file's path.
pub fn temp_file(name: &str, text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write_file(dir.path(), name, text);
    (dir, p)
}

/// The `.toml` files of the repository's directory `rel`, sorted.
pub fn shipped_toml_files(rel: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo_path(rel))
        .unwrap_or_else(|e| panic!("{rel}: {e}"))
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// The services of the fully emulated bench (what `sailbench sail` runs), in stepping order,
/// as rig files name them.
pub const BENCH_SERVICES: [&str; 11] = [
    "physics",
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
];

/// The run the one-process and two-sided record comparisons sail: theta 45, one loop, seed 3.
pub const RECORD_RUN: [&str; 6] = ["--node-theta", "45", "--loops", "1", "--seed", "3"];

/// The run record (one JSON line) of [`RECORD_RUN`] on `hal-emulated`, in one process:
/// what the same run over any rig and link must give.
pub fn one_process_record() -> String {
    let mut args = s(&["rig", "up", "hal-emulated", "--json"]);
    args.extend(s(&RECORD_RUN));
    let out = run_ok(&args, Duration::from_secs(120));
    String::from_utf8(out.stdout)
        .expect("utf-8")
        .trim()
        .to_string()
}

/// The time a campaign may take in these tests.
pub const CAMPAIGN_T: Duration = Duration::from_secs(300);

/// `sailbench campaign <scenario> --out <out> --quiet`, then `extra`, to its end.
pub fn campaign(scenario: impl AsRef<Path>, out: &Path, extra: &[String]) -> Output {
    let mut args = s(&[
        "campaign",
        &scenario.as_ref().display().to_string(),
        "--out",
    ]);
    args.push(out.display().to_string());
    args.push("--quiet".into());
    args.extend_from_slice(extra);
    run(&args, CAMPAIGN_T)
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
    sailbench(&args)
}

/// Records one `sail_cmd` run of `limit_s` to `path`; panics with its error output if it fails.
pub fn sail_recording(limit_s: &str, path: &Path) {
    let cmd = sail_cmd(limit_s, &["--record", path.to_str().expect("UTF-8 path")]);
    succeeded(Guard::spawn(cmd).wait_output(Duration::from_secs(120)));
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

/// Starts the child `make(port)` that listens on TCP `port` of 127.0.0.1, and waits until
/// `/proc` shows it listening there; when the port was taken between the check and the
/// child's bind (the child exits saying so), starts it again on another free port.
pub fn spawn_listening(make: impl Fn(u16) -> Command, timeout: Duration) -> (Guard, u16) {
    const TRIES: usize = 10;
    let mut last = String::new();
    for _ in 0..TRIES {
        let port = free_port();
        let mut guard = Guard::spawn(make(port));
        let start = Instant::now();
        loop {
            let child = guard.0.as_mut().expect("child");
            if listens(child.id(), port) {
                return (guard, port);
            }
            if child.try_wait().expect("try_wait").is_some() {
                let out = collect(guard.0.take().expect("child"));
                last = String::from_utf8_lossy(&out.stderr).into_owned();
                if last.contains("Address already in use") {
                    break;
                }
                panic!(
                    "the child listening on {port} exited ({}):\n{last}",
                    out.status
                );
            }
            if start.elapsed() > timeout {
                panic!("nothing listened on 127.0.0.1:{port} within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    panic!("no port of {TRIES} could be bound by the child: {last}")
}

/// Whether process `pid` holds a TCP socket listening on `port` (from `/proc`: a connection
/// would be accepted by whatever else took the port too).
pub fn listens(pid: u32, port: u16) -> bool {
    const LISTEN: &str = "0A";
    let port = format!(":{port:04X}");
    let inodes: Vec<String> = ["/proc/net/tcp", "/proc/net/tcp6"]
        .iter()
        .filter_map(|f| std::fs::read_to_string(f).ok())
        .flat_map(|t| {
            t.lines()
                .skip(1)
                .filter_map(|l| {
                    let f: Vec<&str> = l.split_whitespace().collect();
                    (f.len() > 9 && f[1].ends_with(&port) && f[3] == LISTEN)
                        .then(|| format!("socket:[{}]", f[9]))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    let Ok(fds) = std::fs::read_dir(format!("/proc/{pid}/fd")) else {
        return false;
    };
    fds.flatten().any(|fd| {
        std::fs::read_link(fd.path())
            .is_ok_and(|l| inodes.iter().any(|i| l.to_str() == Some(i.as_str())))
    })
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

/// A process whose stdout lines are collected as they come; SIGTERM, then SIGKILL, on drop
/// (so `rig up` stops its own children).
pub struct Live {
    child: Option<Child>,
    /// Each line with when it came.
    pub lines: Arc<Mutex<Vec<(Instant, String)>>>,
}

impl Live {
    pub fn spawn(mut cmd: Command) -> Self {
        cmd.stdout(Stdio::piped()).stderr(Stdio::inherit());
        let mut child = cmd.spawn().expect("spawn");
        let out = child.stdout.take().expect("stdout");
        let lines = Arc::new(Mutex::new(Vec::new()));
        let sink = Arc::clone(&lines);
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                sink.lock().unwrap().push((Instant::now(), line));
            }
        });
        Self {
            child: Some(child),
            lines,
        }
    }

    /// The first line containing every needle, waiting at most `timeout`.
    pub fn wait_line(&self, needles: &[&str], timeout: Duration) -> Option<(Instant, String)> {
        wait_for(timeout, || {
            self.lines
                .lock()
                .unwrap()
                .iter()
                .find(|(_, l)| needles.iter().all(|n| l.contains(n)))
                .cloned()
        })
    }

    /// The child's pid while it has not been waited for.
    pub fn id(&self) -> Option<u32> {
        self.child.as_ref().map(Child::id)
    }

    pub fn text(&self) -> String {
        let l = self.lines.lock().unwrap();
        l.iter()
            .map(|(_, s)| s.as_str())
            .collect::<Vec<_>>()
            .join("\n")
    }

    /// Waits for the exit within `timeout`.
    pub fn wait(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let child = self.child.as_mut()?;
        let status = wait_for(timeout, || child.try_wait().ok().flatten());
        if status.is_some() {
            self.child = None;
        }
        status
    }
}

impl Drop for Live {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            if let Ok(pid) = i32::try_from(c.id()) {
                // SAFETY: kill(2) on our own, not yet reaped child.
                unsafe {
                    libc::kill(pid, libc::SIGTERM);
                }
            }
            if wait_for(Duration::from_secs(10), || c.try_wait().ok().flatten()).is_none() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

/// A CA and the pc, pi and router certificates for `host`, in `dir/certs`.
pub fn make_certs(dir: &Path, host: &str) -> PathBuf {
    let certs = dir.join("certs");
    let mut args = s(&["certs", "--out"]);
    args.push(certs.display().to_string());
    args.extend(s(&["--host", host]));
    run_ok(&args, Duration::from_secs(30));
    certs
}

/// A secured real-time rig file in `dir`: the motor controller on the PC, the devices on the
/// Pi, QUIC at `ep` with mutual TLS from `certs` and the access list; bus rig `rig`.
pub fn write_rig(dir: &Path, certs: &Path, ep: &str, rig: &str) -> PathBuf {
    let text = format!(
        r#"name = "secured"
bus_rig = "{rig}"
clock = "realtime"
[failsafe]
command_timeout_ms = 200
[zenoh]
topology = "router"
endpoint = "{ep}"
lease_ms = 1000
[zenoh.tls]
certs_dir = "{certs}"
[zenoh.acl]
controller_cn = "sailbench-pc"
boat_cns = ["sailbench-pi"]
[services.motor]
side = "pc"
transport = "zenoh"
[services.devices]
side = "pi"
transport = "zenoh"
"#,
        certs = certs.display()
    );
    let p = dir.join("secured.toml");
    std::fs::write(&p, text).expect("rig file");
    p
}

/// The secured real-time rig of [`write_rig`] with QUIC at `host:port`, both sides up and
/// the boat joined; its files in `dir`.
pub struct Secured {
    pub dir: tempfile::TempDir,
    pub certs: PathBuf,
    pub ep: String,
    /// The bus rig.
    pub rig: String,
    pub pc: Live,
    pub pi: Live,
}

impl Secured {
    /// `side(pc, args)` is the command of one side's `rig up` (`pc`: the PC's side).
    pub fn up(
        host: &str,
        port: u16,
        rig: String,
        side: impl Fn(bool, &[String]) -> Command,
    ) -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        let certs = make_certs(dir.path(), host);
        let ep = format!("quic/{host}:{port}");
        let file = write_rig(dir.path(), &certs, &ep, &rig)
            .display()
            .to_string();
        let up = |side_args: &[&str]| {
            let mut a = s(&["rig", "up", &file]);
            a.extend(s(side_args));
            a
        };
        let pc = Live::spawn(side(true, &up(&["--side", "pc", "--duration-s", "120"])));
        let pi = Live::spawn(side(false, &up(&["--side", "pi"])));
        assert!(
            pc.wait_line(&["peer 'devices' up"], Duration::from_secs(60))
                .is_some(),
            "the boat never joined over QUIC at {ep}:\n{}\n---\n{}",
            pc.text(),
            pi.text()
        );
        Self {
            dir,
            certs,
            ep,
            rig,
            pc,
            pi,
        }
    }
}

/// A zenoh client config with the TLS identity `who` (as an operator's tool would use).
pub fn identity(dir: &Path, certs: &Path, who: &str) -> PathBuf {
    let f = |n: &str| certs.join(n).display().to_string();
    let text = format!(
        r#"{{ transport: {{ link: {{ tls: {{ root_ca_certificate: "{ca}", connect_certificate: "{c}", connect_private_key: "{k}", listen_certificate: "{c}", listen_private_key: "{k}", enable_mtls: true }} }} }} }}"#,
        ca = f("ca.pem"),
        c = f(&format!("{who}.pem")),
        k = f(&format!("{who}-key.pem")),
    );
    let p = dir.join(format!("{who}.json5"));
    std::fs::write(&p, text).expect("identity file");
    p
}

/// The bus flags of a zenoh client of rig `rig` at `ep` with the identity file `id`.
pub fn client(rig: &str, ep: &str, id: &Path) -> Vec<String> {
    s(&[
        "--backend",
        "zenoh",
        "--rig",
        rig,
        "--zenoh-mode",
        "client",
        "--connect",
        ep,
        "--zenoh-config",
        &id.display().to_string(),
    ])
}

#[test]
fn test_ports_stay_out_of_the_ephemeral_range() {
    // Linux's default range: the window below it, from 10000.
    assert_eq!(port_window(32_768, 60_999), (10_000, 22_768));
    // A range widened down to 16000 (as some sandboxes do): below it still.
    assert_eq!(port_window(16_000, 65_535), (10_000, 6_000));
    // A range from 10000 up: the ports above it.
    assert_eq!(port_window(10_000, 60_000), (60_001, 5_535));
    // Nearly everything ephemeral: the window from 1024.
    assert_eq!(port_window(4_000, 65_535), (1_024, 2_976));
    // Nothing left: the whole unprivileged range, with a warning.
    assert_eq!(port_window(1_024, 65_535), (1_024, 64_512));
    let (first, span) = *PORT_WINDOW;
    let port = usize::from(free_port());
    assert!((first..first + span).contains(&port), "{port}");
}

#[test]
fn a_listener_whose_port_was_taken_meanwhile_gets_another() {
    let held = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let taken = held.local_addr().expect("addr").port();
    let calls = std::cell::Cell::new(0);
    let (_bus, port) = open_listening(
        |p| {
            calls.set(calls.get() + 1);
            let p = if calls.get() == 1 { taken } else { p };
            zenoh_config("retry", Some(p), None)
        },
        "rx",
    );
    assert_eq!(
        calls.get(),
        2,
        "the taken port is tried first, then another"
    );
    assert_ne!(port, taken);
}

#[test]
fn a_child_whose_port_was_taken_meanwhile_is_started_on_another() {
    let held = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let taken = held.local_addr().expect("addr").port();
    assert!(
        listens(std::process::id(), taken),
        "this process holds {taken}"
    );
    let space = IoxSpace::new("spawnretry");
    let calls = std::cell::Cell::new(0);
    let (mut guard, port) = spawn_listening(
        |p| {
            calls.set(calls.get() + 1);
            let p = if calls.get() == 1 { taken } else { p };
            let mut args = s(&["bridge", "--duration-s", "30", "--listen"]);
            args.push(format!("tcp/127.0.0.1:{p}"));
            args.extend(space.flags("spawnretry"));
            sailbench(&args)
        },
        Duration::from_secs(20),
    );
    assert_eq!(
        calls.get(),
        2,
        "the taken port is tried first, then another"
    );
    assert_ne!(port, taken);
    let child = guard.0.as_mut().expect("child");
    assert!(listens(child.id(), port));
    assert!(!listens(child.id(), taken));
}
