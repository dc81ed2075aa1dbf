//! Hostile inputs: cluster_optimize_plan (see tests/hostile/mod.rs).
//!
//! Defects 1 to 3 of the last probe, pinned: a line break in a value the cluster commands
//! write into a script or manifest (a third YAML document, a privileged Pod, beside the two
//! Jobs), an `optimize` step that spun for ever, and a scenario that planned 10^8 runs and
//! aborted at 7 GB.

use crate::common::*;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// How long any command here may take before it counts as hung (it is killed then).
const HUNG: Duration = Duration::from_secs(120);

/// A privileged Pod mounting the host's `/`: what a line break in the manifest's header
/// would add as a third document.
const POD: &str = "\n---\napiVersion: v1\nkind: Pod\nmetadata:\n  name: root\nspec:\n  \
    containers:\n  - name: x\n    image: busybox\n    securityContext:\n      privileged: true\n    \
    volumeMounts:\n    - {name: host, mountPath: /host}\n  volumes:\n  - name: host\n    \
    hostPath:\n      path: /\n#";

/// A small scenario of two runs in `dir` (`extra` goes into `[runs]`).
fn scenario(dir: &Path, extra: &str) -> PathBuf {
    let text = format!(
        "name = \"small\"\n[runs]\ntheta_deg = [40, 44]\nloops = 1\nseeds = [1, 2]\n{extra}\n\
         [outputs]\nseries = false\nrecord = false\n"
    );
    write_file(dir, "small.toml", &text)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Runs `args`; it must fail, naming `flag` and the line break, and write no manifest.
fn refused(args: &[&str], flag: &str) -> String {
    let out = run(&s(args), HUNG);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert!(!out.status.success(), "accepted: {stdout}");
    assert!(
        stderr.contains(&format!("{flag} \"")) && stderr.contains("line breaks"),
        "{flag}: {stderr}"
    );
    assert!(stderr.contains("U+000A"), "names the character: {stderr}");
    assert!(
        !stdout.contains("kind:"),
        "a manifest was written: {stdout}"
    );
    stderr
}

#[test]
fn a_line_break_in_out_or_mount_is_refused_by_both_cluster_engines_naming_the_flag() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), "");
    let sc = sc.to_str().expect("UTF-8");
    let out = format!("/campaigns/x{POD}");
    let mount = format!("/campaigns{POD}");
    let k8s = [
        "cluster",
        "k8s",
        sc,
        "--tasks",
        "2",
        "--image",
        "sailbench:1",
    ];
    for (extra, flag) in [
        (
            vec!["--out", out.as_str(), "--mount", "/campaigns"],
            "--out",
        ),
        // Without --mount, the mount is the parent of --out: still --out is named.
        (vec!["--out", out.as_str()], "--out"),
        (
            vec!["--out", "/campaigns/run", "--mount", mount.as_str()],
            "--mount",
        ),
    ] {
        refused(&[&k8s[..], &extra[..]].concat(), flag);
    }
    let shared = tmp.path().join("shared");
    let slurm_out = format!("{}{POD}", shared.display());
    refused(
        &["cluster", "slurm", sc, "--out", &slurm_out, "--tasks", "2"],
        "--out",
    );
    assert!(
        !shared.exists() && std::fs::read_dir(tmp.path()).expect("tmp").count() == 1,
        "nothing but the scenario is written"
    );
}

#[test]
fn an_odd_but_legitimate_out_gives_a_manifest_of_exactly_the_two_jobs() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), "");
    let out = "/campaigns/run 1: \"quoted\" 'single' # not a comment: [a] {b} &c *d";
    let res = run(
        &s(&[
            "cluster",
            "k8s",
            sc.to_str().expect("UTF-8"),
            "--out",
            out,
            "--tasks",
            "2",
            "--image",
            "sailbench:1",
        ]),
        HUNG,
    );
    let manifest = text(&res.stdout);
    assert!(res.status.success(), "{}", text(&res.stderr));
    let docs: Vec<serde_yaml::Value> = serde_yaml::Deserializer::from_str(&manifest)
        .map(|d| serde::Deserialize::deserialize(d).expect("a YAML document"))
        .collect();
    assert_eq!(docs.len(), 2, "{manifest}");
    for (d, name) in docs
        .iter()
        .zip(["sailbench-small-shards", "sailbench-small-merge"])
    {
        assert_eq!(d["apiVersion"], "batch/v1", "{manifest}");
        assert_eq!(d["kind"], "Job", "{manifest}");
        assert_eq!(d["metadata"]["name"], name, "{manifest}");
        assert_eq!(
            d.as_mapping().expect("a mapping").len(),
            4,
            "apiVersion, kind, metadata and spec only: {manifest}"
        );
        let pod = &d["spec"]["template"]["spec"];
        assert_eq!(pod["containers"].as_sequence().map(Vec::len), Some(1));
        assert_eq!(pod["volumes"].as_sequence().map(Vec::len), Some(1));
        assert!(pod["volumes"][0]["hostPath"].is_null(), "{manifest}");
        assert_eq!(
            pod["containers"][0]["volumeMounts"][0]["mountPath"],
            "/campaigns"
        );
    }
    let merge = &docs[1]["spec"]["template"]["spec"]["containers"][0]["command"];
    assert_eq!(merge[3], serde_yaml::Value::from(format!("{out}/shards")));
    assert_eq!(merge[5], serde_yaml::Value::from(out));
    let head: Vec<&str> = manifest.lines().take_while(|l| *l != "---").collect();
    assert!(
        !head.is_empty() && head.iter().all(|l| l.starts_with('#')),
        "{manifest}"
    );
}

/// The arguments of `optimize` on `sc` into `out` with one job, then `args`.
fn optimize_args(sc: &Path, out: &Path, args: &[&str]) -> Vec<String> {
    let mut a = s(&[
        "optimize",
        sc.to_str().expect("UTF-8"),
        "--out",
        out.to_str().expect("UTF-8"),
        "--jobs",
        "1",
    ]);
    a.extend(s(args));
    a
}

/// Runs `optimize` with `args` on `sc` within [`HUNG`] (killed and failed past it).
fn optimize(sc: &Path, out: &Path, args: &[&str]) -> std::process::Output {
    run(&optimize_args(sc, out, args), HUNG)
}

#[test]
fn an_optimize_step_that_gives_no_bounded_lattice_ends_with_a_named_error() {
    let tmp = tempfile::tempdir().expect("tmp");
    let theta = scenario(tmp.path(), "");
    let both_dir = tmp.path().join("both");
    std::fs::create_dir(&both_dir).expect("dir");
    let both = scenario(&both_dir, "motor_duty = [0.3, 0.9]");
    for (i, (sc, args, want)) in [
        (
            &theta,
            "--theta-step=1.7e308",
            ["--theta-step 1.7e308: expected", "at most 90"],
        ),
        (
            &both,
            "--duty-step=1e308",
            ["--duty-step 1e308: expected", "at most 1"],
        ),
        (
            &theta,
            "--theta-step=inf",
            ["--theta-step inf: expected", "positive"],
        ),
        (
            &theta,
            "--theta-step=NaN",
            ["--theta-step NaN: expected", "positive"],
        ),
        (
            &theta,
            "--theta-step=-1",
            ["--theta-step -1: expected", "positive"],
        ),
        (
            &theta,
            "--theta-step=1e-9",
            ["--theta-step 1e-9: ", "lattice points"],
        ),
        (
            &both,
            "--duty-step=1e-300",
            ["--duty-step 1e-300: ", "lattice points"],
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let out = tmp.path().join(format!("out{i}"));
        let res = optimize(sc, &out, &[args]);
        let err = text(&res.stderr);
        assert!(!res.status.success(), "{args}: {err}");
        assert!(want.iter().all(|w| err.contains(w)), "{args}: {err}");
        let sailed = std::fs::read_dir(out.join("runs")).map_or(0, |d| d.count());
        assert_eq!(
            sailed, 0,
            "{args}: runs were sailed before the step was checked"
        );
    }
}

#[test]
fn optimize_stopped_by_sigterm_ends() {
    // Enough runs that the signal comes while it sails.
    let (tmp, p) = temp_file(
        "long.toml",
        "name = \"long\"\n[runs]\ntheta_deg = [30, 55]\nloops = 30\nrepetitions = 8\n\
         [outputs]\nseries = false\nrecord = false\n",
    );
    let out = tmp.path().join("out");
    let g = Guard::spawn(sailbench(&optimize_args(&p, &out, &[])));
    let started = wait_for(HUNG, || out.join("runs").exists().then_some(()));
    assert!(started.is_some(), "optimize never began sailing");
    let pid = g.0.as_ref().expect("child").id() as libc::pid_t;
    // SAFETY: kill(2) on the child this test started and still holds.
    unsafe { libc::kill(pid, libc::SIGTERM) };
    let res = g.wait_output(HUNG);
    let err = text(&res.stderr);
    assert!(err.contains("optimize: stopping (signal"), "{err}");
    assert!(
        res.status.success() || err.contains("stopped by a signal"),
        "{}: {err}",
        res.status
    );
}

/// Runs `args` with its output in `dir`, within [`HUNG`] (killed and failed past it);
/// returns its exit status, standard error and peak resident memory in KiB, from wait4(2)
/// of this child alone.
fn run_measured(args: &[String], dir: &Path) -> (std::process::ExitStatus, String, i64) {
    use std::os::unix::process::ExitStatusExt as _;
    let err_path = dir.join("stderr");
    let mut cmd = sailbench(args);
    cmd.stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&err_path).expect("stderr file"));
    let child = cmd.spawn().expect("spawn sailbench");
    let pid = child.id() as libc::pid_t;
    let start = Instant::now();
    let mut status = 0;
    // SAFETY: a zeroed rusage is a valid value for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: wait4 on our own child with valid pointers; it reaps only that child.
        let got = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        assert!(got >= 0, "wait4: {}", std::io::Error::last_os_error());
        if got == pid {
            break;
        }
        if start.elapsed() > HUNG {
            // SAFETY: kill(2) and wait4(2) on our own child, not yet reaped.
            unsafe {
                libc::kill(pid, libc::SIGKILL);
                libc::wait4(pid, &mut status, 0, &mut usage);
            }
            panic!(
                "sailbench did not finish within {HUNG:?} ({} KiB at most):\n{}",
                usage.ru_maxrss,
                std::fs::read_to_string(&err_path).unwrap_or_default()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(child);
    let err = std::fs::read_to_string(&err_path).expect("stderr");
    (
        std::process::ExitStatus::from_raw(status),
        err,
        usage.ru_maxrss,
    )
}

#[test]
fn a_scenario_of_a_hundred_million_runs_is_refused_before_they_are_planned() {
    let tmp = tempfile::tempdir().expect("tmp");
    let p = tmp.path().join("huge.toml");
    // 100 000 distinct angles in (0, 90), each written with four decimals, and 1 000
    // repetitions: 10^8 runs from a file of about 900 KB.
    let thetas: Vec<String> = (1..=100_000u32)
        .map(|k| format!("{:.4}", f64::from(k) * 0.0008))
        .collect();
    let body = format!(
        "name = \"huge\"\n[runs]\ntheta_deg = [{}]\nloops = 1\nrepetitions = 1000\n",
        thetas.join(", ")
    );
    std::fs::write(&p, &body).expect("write");
    assert!(body.len() > 800_000, "{} bytes", body.len());
    let file = p.to_str().expect("UTF-8");
    let (status, err, peak_kib) = run_measured(&s(&["scenario", "check", file]), tmp.path());
    assert!(!status.success(), "accepted: {err}");
    for want in [
        file,
        "runs.theta_deg x runs.repetitions",
        "100000 x 1000 = 100000000 runs",
        "at most 1000000 runs",
    ] {
        assert!(err.contains(want), "{want}: {err}");
    }
    // The file's own text and its parsed lists are a few MB; a plan of its runs would be
    // gigabytes (it was 7 GB when it aborted).
    assert!(peak_kib < 512 * 1024, "peak resident memory {peak_kib} KiB");
}
