//! A campaign on a real Slurm: a one-node cluster of the test's own (munged, slurmctld and
//! slurmd on loopback ports of its own, config and state in a temp dir), the job array and
//! the merge job that `sailbench cluster slurm --submit` submits, and the merged campaign
//! against the one-machine one.
//!
//! Needs root (munged runs as the `munge` user, slurmd as root) and Debian's `slurmctld`,
//! `slurmd` and `munge`, which `.ci/setup` installs; skipped with a message when not root.

use crate::common;

use std::ffi::CString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;

const T: Duration = Duration::from_secs(300);

/// The uid and gid of a user.
fn user_ids(name: &str) -> Option<(u32, u32)> {
    let c = CString::new(name).ok()?;
    // SAFETY: getpwnam reads the user database; the returned record is copied at once, and
    // this test reads it from one thread.
    let pw = unsafe { libc::getpwnam(c.as_ptr()) };
    if pw.is_null() {
        return None;
    }
    // SAFETY: non-null, so it points at a valid passwd record.
    let pw = unsafe { &*pw };
    Some((pw.pw_uid, pw.pw_gid))
}

fn chown(p: &Path, uid: u32, gid: u32) {
    std::os::unix::fs::chown(p, Some(uid), Some(gid))
        .unwrap_or_else(|e| panic!("chown {}: {e}", p.display()));
}

fn chmod(p: &Path, mode: u32) {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(mode))
        .unwrap_or_else(|e| panic!("chmod {}: {e}", p.display()));
}

fn mkdir(p: &Path) -> PathBuf {
    std::fs::create_dir_all(p).unwrap_or_else(|e| panic!("mkdir {}: {e}", p.display()));
    p.to_path_buf()
}

/// The cluster's daemons; dropping it cancels the cluster's jobs and stops each daemon by
/// its pid (SIGTERM, then SIGKILL after a bounded wait), so a failing test leaves none.
struct Cluster {
    conf: PathBuf,
    dir: PathBuf,
    /// munged, slurmctld, slurmd, in start order.
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    /// A Slurm client command against this cluster.
    fn cmd(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf).stdin(Stdio::null());
        c
    }

    /// Runs a Slurm client within `timeout`; its standard output.
    fn query(&self, program: &str, args: &[&str]) -> String {
        let mut c = self.cmd(program);
        c.args(args);
        let out = Guard::spawn(c).wait_output(Duration::from_secs(30));
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// The daemons' logs, for a failure message.
    fn logs(&self) -> String {
        let mut text = String::new();
        for f in ["slurmctld.log", "slurmd.log", "munged.log"] {
            let p = self.dir.join("log").join(f);
            let t = std::fs::read_to_string(&p).unwrap_or_default();
            let tail: Vec<&str> = t.lines().rev().take(30).collect();
            text.push_str(&format!("--- {f} (last lines)\n"));
            for l in tail.into_iter().rev() {
                text.push_str(l);
                text.push('\n');
            }
        }
        text
    }

    fn alive(&mut self) -> Result<(), String> {
        for (name, c) in &mut self.daemons {
            if let Ok(Some(st)) = c.try_wait() {
                return Err(format!("{name} exited: {st}"));
            }
        }
        Ok(())
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.daemons.len() == 3 {
            let mut c = self.cmd("scancel");
            c.args(["--user", "root"])
                .stdout(Stdio::null())
                .stderr(Stdio::null());
            if let Ok(mut child) = c.spawn() {
                let start = Instant::now();
                while start.elapsed() < Duration::from_secs(10) {
                    if let Ok(Some(_)) = child.try_wait() {
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
                let _ = child.kill();
                let _ = child.wait();
            }
        }
        // Stopped in reverse order: slurmd, slurmctld, then munged.
        while let Some((_, mut c)) = self.daemons.pop() {
            // SAFETY: kill on the pid of our own child, which has not been reaped yet.
            unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
            let start = Instant::now();
            loop {
                match c.try_wait() {
                    Ok(Some(_)) => break,
                    _ if start.elapsed() > Duration::from_secs(10) => {
                        let _ = c.kill();
                        let _ = c.wait();
                        break;
                    }
                    _ => std::thread::sleep(Duration::from_millis(50)),
                }
            }
        }
    }
}

fn spawn(name: &'static str, mut cmd: Command, log: &Path) -> (&'static str, Child) {
    let out = std::fs::File::create(log).expect("log file");
    let err = out.try_clone().expect("log file");
    cmd.stdin(Stdio::null()).stdout(out).stderr(err);
    let child = cmd
        .spawn()
        .unwrap_or_else(|e| panic!("{name}: {e} (is it installed? .ci/setup installs it)"));
    (name, child)
}

/// A daemon's program: Debian puts them in /usr/sbin, which a PATH may lack.
fn daemon(name: &str) -> Command {
    let sbin = Path::new("/usr/sbin").join(name);
    Command::new(if sbin.exists() {
        sbin
    } else {
        PathBuf::from(name)
    })
}

fn hostname() -> String {
    let h = read_text(Path::new("/proc/sys/kernel/hostname"));
    h.trim().to_string()
}

/// Starts munged, slurmctld and slurmd under `dir` (made traversable for munge).
fn start_cluster(dir: &Path) -> Cluster {
    let (muid, mgid) = user_ids("munge").expect("the munge user (Debian's munge package)");
    chmod(dir, 0o755);
    // munged: key, socket, log and seed in directories of its own, owned by munge.
    let m = mkdir(&dir.join("munge"));
    let (etc, run, lib) = (
        mkdir(&m.join("etc")),
        mkdir(&m.join("run")),
        mkdir(&m.join("lib")),
    );
    let log = mkdir(&dir.join("log"));
    let key: Vec<u8> = {
        use std::io::Read as _;
        let mut k = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut k))
            .expect("random key");
        k
    };
    std::fs::write(etc.join("munge.key"), key).expect("key");
    chmod(&etc.join("munge.key"), 0o400);
    for (p, mode) in [(&m, 0o755), (&etc, 0o700), (&run, 0o755), (&lib, 0o700)] {
        chmod(p, mode);
        chown(p, muid, mgid);
    }
    chown(&etc.join("munge.key"), muid, mgid);
    let socket = run.join("munge.sock");
    let mut cluster = Cluster {
        conf: dir.join("slurm.conf"),
        dir: dir.to_path_buf(),
        daemons: Vec::new(),
    };
    let mut munged = daemon("munged");
    munged
        .arg("--foreground")
        .arg(format!("--socket={}", socket.display()))
        .arg(format!("--key-file={}", etc.join("munge.key").display()))
        .arg(format!("--log-file={}", log.join("munged.log").display()))
        .arg(format!("--pid-file={}", run.join("munged.pid").display()))
        .arg(format!("--seed-file={}", lib.join("munged.seed").display()));
    {
        use std::os::unix::process::CommandExt as _;
        munged.uid(muid).gid(mgid);
    }
    std::fs::write(log.join("munged.log"), "").expect("log");
    chown(&log, muid, mgid);
    chown(&log.join("munged.log"), muid, mgid);
    cluster
        .daemons
        .push(spawn("munged", munged, &dir.join("munged.out")));
    let up = wait_for(Duration::from_secs(20), || socket.exists().then_some(()));
    assert!(
        up.is_some(),
        "munged did not make its socket: {}",
        std::fs::read_to_string(dir.join("munged.out")).unwrap_or_default()
    );

    let (ctld_port, d_port) = (free_port(), free_port());
    let host = hostname();
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let state = mkdir(&dir.join("state"));
    let spool = mkdir(&dir.join("spool"));
    mkdir(&spool.join("n1"));
    let conf = format!(
        "ClusterName=sailbenchtest\n\
         SlurmctldHost={host}(127.0.0.1)\n\
         SlurmctldPort={ctld_port}\n\
         SlurmdPort={d_port}\n\
         AuthType=auth/munge\n\
         AuthInfo=socket={socket}\n\
         CredType=cred/munge\n\
         SlurmUser=root\n\
         SlurmdUser=root\n\
         StateSaveLocation={state}\n\
         SlurmdSpoolDir={spool}/%n\n\
         SlurmctldPidFile={dir}/slurmctld.pid\n\
         SlurmdPidFile={dir}/slurmd.pid\n\
         SlurmctldLogFile={log}/slurmctld.log\n\
         SlurmdLogFile={log}/slurmd.log\n\
         ProctrackType=proctrack/linuxproc\n\
         TaskPlugin=task/none\n\
         JobAcctGatherType=jobacct_gather/none\n\
         AccountingStorageType=accounting_storage/none\n\
         SelectType=select/cons_tres\n\
         SelectTypeParameters=CR_Core\n\
         MpiDefault=none\n\
         SwitchType=switch/none\n\
         ReturnToService=2\n\
         MailProg=/bin/true\n\
         SlurmdParameters=config_overrides\n\
         NodeName=n1 NodeHostname={host} NodeAddr=127.0.0.1 CPUs={cpus} State=UNKNOWN\n\
         PartitionName=bench Nodes=n1 Default=YES MaxTime=INFINITE State=UP\n",
        socket = socket.display(),
        state = state.display(),
        spool = spool.display(),
        dir = dir.display(),
        log = log.display(),
    );
    std::fs::write(&cluster.conf, conf).expect("slurm.conf");
    let mut ctld = daemon("slurmctld");
    ctld.env("SLURM_CONF", &cluster.conf)
        .arg("-D")
        .arg("-f")
        .arg(&cluster.conf);
    cluster
        .daemons
        .push(spawn("slurmctld", ctld, &dir.join("slurmctld.out")));
    let mut d = daemon("slurmd");
    d.env("SLURM_CONF", &cluster.conf)
        .args(["-D", "-N", "n1", "-f"])
        .arg(&cluster.conf);
    cluster
        .daemons
        .push(spawn("slurmd", d, &dir.join("slurmd.out")));
    let idle = wait_for(Duration::from_secs(60), || {
        if cluster.alive().is_err() {
            return Some(false);
        }
        let state = cluster.query("sinfo", &["--noheader", "--format=%T"]);
        (state.trim() == "idle").then_some(true)
    });
    if idle != Some(true) {
        panic!(
            "the node did not come up idle ({:?}):\n{}",
            cluster.alive(),
            cluster.logs()
        );
    }
    cluster
}

/// A job's state (`scontrol show job`), e.g. PENDING, RUNNING, COMPLETED.
fn job_state(c: &Cluster, id: &str) -> String {
    let text = c.query("scontrol", &["--oneliner", "show", "job", id]);
    text.split_whitespace()
        .find_map(|kv| kv.strip_prefix("JobState="))
        .unwrap_or("")
        .to_string()
}

#[test]
fn a_four_task_slurm_array_and_its_merge_give_the_one_machine_campaign() {
    if !is_root() {
        skip("the Slurm test needs root (munged runs as munge, slurmd as root)");
        return;
    }
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = write_file(
        tmp.path(),
        "tiny.toml",
        "name = \"slurm-tiny\"\n[runs]\ntheta_deg = [40, 50]\nloops = 1\nseeds = [1, 2, 3, 4]\n\
         [stop]\ntime_limit_s = 150.0\n[outputs]\nseries_rate_hz = 1.0\n",
    );
    let one = tmp.path().join("one");
    succeeded(campaign(&sc, &one, &[]));
    let sc = sc.display().to_string();

    // munged runs as munge: the temp dir must be traversable.
    chmod(tmp.path(), 0o755);
    let cluster = start_cluster(&mkdir(&tmp.path().join("slurm")));
    let shared = tmp.path().join("shared");
    let mut cmd = sailbench(&s(&[
        "cluster",
        "slurm",
        &sc,
        "--out",
        &shared.display().to_string(),
        "--tasks",
        "4",
        "--partition",
        "bench",
        "--submit",
    ]));
    cmd.env("SLURM_CONF", &cluster.conf);
    let out = Guard::spawn(cmd).wait_output(Duration::from_secs(60));
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{text}{}\n{}",
        String::from_utf8_lossy(&out.stderr),
        cluster.logs()
    );
    let id = |what: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(what))
            .map(|s| s.trim().to_string())
            .unwrap_or_else(|| panic!("no {what:?} in {text}"))
    };
    let (array, merge) = (id("array job "), id("merge job "));
    let script = read_text(&shared.join("slurm/shards.sbatch"));
    assert!(
        script.contains("#SBATCH --array=0-3") && script.contains(BIN),
        "{script}"
    );

    // The merge depends on the whole array; wait for it (bounded).
    let end = wait_for(T, || {
        let st = job_state(&cluster, &merge);
        (!st.is_empty()
            && !["PENDING", "RUNNING", "CONFIGURING", "COMPLETING"].contains(&st.as_str()))
        .then_some(st)
    });
    let logs = || {
        let mut t = String::new();
        if let Ok(rd) = std::fs::read_dir(shared.join("slurm/logs")) {
            for e in rd.flatten() {
                t.push_str(&format!(
                    "--- {}\n{}",
                    e.path().display(),
                    std::fs::read_to_string(e.path()).unwrap_or_default()
                ));
            }
        }
        format!("{t}\n{}", cluster.logs())
    };
    assert_eq!(
        end.as_deref(),
        Some("COMPLETED"),
        "merge job {merge} (array {array}: {}):\n{}",
        job_state(&cluster, &array),
        logs()
    );
    for k in 0..4 {
        assert!(
            shared.join(format!("shards/{k}/shard.json")).exists(),
            "shard {k}"
        );
    }
    for f in ["summary.json", "results.csv", "results.json"] {
        assert_eq!(
            read_text(&shared.join(f)),
            read_text(&one.join(f)),
            "{f} of the Slurm campaign differs from one machine's\n{}",
            logs()
        );
    }
    let status = run(
        &s(&["campaign", "status", &shared.display().to_string()]),
        T,
    );
    let text = String::from_utf8_lossy(&status.stdout);
    assert!(
        text.contains("8 runs in 4 shards: 8 done, 0 failed, 0 missing"),
        "{text}"
    );
    drop(cluster);
}
