//! Hostile inputs: campaign_files (see tests/hostile/mod.rs). Campaign directories edited,
//! forged, swapped for FIFOs or shared by two processes: each is refused by name, within a
//! timeout (a child that hangs is killed and the test fails).

use crate::common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;
use sailbench_params::testing::assert_mentions;
// The shard tests' helpers: a command that must succeed or fail, a directory copied.
use crate::shards::{copy_dir, fails, ok};

/// The longest any command here may take; a FIFO that hangs a command fails the test.
const T: Duration = Duration::from_secs(120);

/// Four runs of one loop, in process, without series or recordings (a fraction of a second).
const SMALL: &str = "name = \"small\"\n[runs]\ntheta_deg = [40, 45]\nloops = 1\nseeds = [1, 2]\n\
                     [stop]\ntime_limit_s = 150.0\n[outputs]\nseries = false\nrecord = false\n";

fn p(path: &Path) -> String {
    path.display().to_string()
}

fn scenario(dir: &Path, body: &str) -> String {
    let f = dir.join("small.toml");
    std::fs::write(&f, body).expect("scenario");
    p(&f)
}

fn json(path: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&t).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn write_json(path: &Path, v: &serde_json::Value) {
    std::fs::write(path, serde_json::to_vec_pretty(v).expect("json")).expect("write");
}

fn mkfifo(path: &Path) {
    let _ = std::fs::remove_file(path);
    let made = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo");
    assert!(made.success(), "mkfifo {}", path.display());
}

/// The shards `0/2` and `1/2` of SMALL, sailed into `<dir>/shards/<K>`.
fn two_shards(tmp: &Path) -> (String, PathBuf) {
    let sc = scenario(tmp, SMALL);
    let shared = tmp.join("shared");
    for k in 0..2 {
        ok(&s(&[
            "campaign",
            &sc,
            "--out",
            &p(&shared.join("shards").join(k.to_string())),
            "--shard",
            &format!("{k}/2"),
            "--quiet",
        ]));
    }
    (sc, shared)
}

/// The run ids of each shard, as shard 0's `shard.json` assigns them.
fn assignment(shards: &Path) -> Vec<Vec<String>> {
    let f = json(&shards.join("0").join("shard.json"));
    f["assignment"]["shards"]
        .as_array()
        .expect("shards")
        .iter()
        .map(|s| {
            s.as_array()
                .expect("runs")
                .iter()
                .map(|v| v.as_str().expect("id").to_string())
                .collect()
        })
        .collect()
}

fn merge(shards: &Path, out: &Path) -> Vec<String> {
    s(&["campaign", "merge", &p(shards), "--out", &p(out)])
}

#[test]
fn a_merge_checks_each_record_against_the_plan_not_only_its_id() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (_, shared) = two_shards(tmp.path());
    let a = assignment(&shared.join("shards"));
    let shard_of = |id: &str| {
        a.iter()
            .position(|s| s.iter().any(|r| r == id))
            .expect("owned")
    };
    // A copy of the shards with `edit` applied to the record of run `id`.
    let mut n = 0;
    let mut tampered = |id: &str, edit: &dyn Fn(&mut serde_json::Value)| -> (PathBuf, PathBuf) {
        n += 1;
        let copy = tmp.path().join(format!("t{n}"));
        copy_dir(&shared.join("shards"), &copy);
        let rec = copy
            .join(shard_of(id).to_string())
            .join("runs")
            .join(id)
            .join("record.json");
        let mut v = json(&rec);
        edit(&mut v);
        write_json(&rec, &v);
        (copy, rec)
    };
    let refused = |copy: &Path, rec: &Path, says: &str| {
        let out = tmp.path().join(format!("{}-merged", copy.display()));
        let err = fails(&merge(copy, &out));
        assert!(
            err.contains(&p(rec)) && err.contains("record refused") && err.contains(says),
            "{says}: {err}"
        );
        assert!(!out.join("summary.json").exists(), "nothing was merged");
    };
    // An edited total, even an absurd one.
    let (c, r) = tampered("theta40_s1", &|v| v["total_energy_j"] = (-1e308).into());
    refused(&c, &r, "total_energy_j -1e308");
    // A total that is no longer the sum of its loops.
    let (c, r) = tampered("theta40_s1", &|v| {
        let t = v["total_energy_j"].as_f64().expect("total");
        v["total_energy_j"] = (t * 1.5).into();
    });
    refused(&c, &r, "the sum of its 1 loops' energy_j is");
    // The θ 45 record relabelled as theta40_s2.
    n += 1;
    let copy = tmp.path().join(format!("t{n}"));
    copy_dir(&shared.join("shards"), &copy);
    let from = copy
        .join(shard_of("theta45_s2").to_string())
        .join("runs/theta45_s2/record.json");
    let to = copy
        .join(shard_of("theta40_s2").to_string())
        .join("runs/theta40_s2/record.json");
    let mut v = json(&from);
    v["id"] = "theta40_s2".into();
    write_json(&to, &v);
    refused(
        &copy,
        &to,
        "theta_deg 45: the plan sails run theta40_s2 at theta 40",
    );

    // The untouched shards still merge.
    ok(&merge(&shared.join("shards"), &tmp.path().join("merged")));
}

#[test]
fn an_assignment_forged_alike_in_every_shard_is_checked_against_the_plan() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (sc, shared) = two_shards(tmp.path());
    let shards = shared.join("shards");
    let a = assignment(&shards);
    // Swap the first run of each shard, in every shard.json and on disk, so that the shards
    // agree with each other and with their records.
    let (r0, r1) = (a[0][0].clone(), a[1][0].clone());
    let mut forged = a.clone();
    forged[0][0] = r1.clone();
    forged[1][0] = r0.clone();
    for k in 0..2 {
        let f = shards.join(k.to_string()).join("shard.json");
        let mut v = json(&f);
        v["assignment"]["shards"] = serde_json::json!(forged);
        write_json(&f, &v);
    }
    std::fs::rename(
        shards.join("0/runs").join(&r0),
        shards.join("1/runs").join(&r0),
    )
    .expect("move");
    std::fs::rename(
        shards.join("1/runs").join(&r1),
        shards.join("0/runs").join(&r1),
    )
    .expect("move");
    let out = tmp.path().join("merged");
    let err = fails(&merge(&shards, &out));
    assert_mentions(
        &err,
        &[
            "shard.json",
            "not the one the scenario's plan derives for 2 shards",
            &sc,
        ],
    );
    assert!(!out.join("summary.json").exists(), "nothing was merged");
    // Given the scenario by hand, the same.
    let mut args = merge(&shards, &out);
    args.extend(s(&["--scenario", &sc]));
    let err = fails(&args);
    assert!(err.contains("the scenario's plan derives"), "{err}");
}

#[test]
fn a_resume_checks_the_records_it_keeps() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), SMALL);
    let out = tmp.path().join("one");
    let args = s(&["campaign", &sc, "--out", &p(&out), "--quiet"]);
    ok(&args);
    let rec = out.join("runs/theta45_s1/record.json");
    let mut v = json(&rec);
    v["total_energy_j"] = serde_json::json!(1.0);
    v["loops"][0]["energy_j"] = serde_json::json!(1.0);
    v["seed"] = serde_json::json!(7);
    write_json(&rec, &v);
    let err = fails(&args);
    assert_mentions(
        &err,
        &[
            &p(&rec),
            "seed 7: the plan sails run theta45_s1 with seed 1",
        ],
    );
}

#[test]
fn fifos_in_a_campaign_directory_are_refused_not_read_for_ever() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (_, shared) = two_shards(tmp.path());
    let a = assignment(&shared.join("shards"));
    let shard_dir = |k: usize| shared.join("shards").join(k.to_string());
    // A FIFO as a record: status and merge name it.
    let copy = tmp.path().join("record-fifo");
    copy_dir(&shared.join("shards"), &copy);
    let rec = copy.join("1/runs").join(&a[1][0]).join("record.json");
    mkfifo(&rec);
    for args in [
        s(&["campaign", "status", &p(&copy)]),
        merge(&copy, &tmp.path().join("m1")),
    ] {
        let err = fails(&args);
        assert_mentions(&err, &[&p(&rec), "a FIFO; expected a regular file"]);
    }
    // A FIFO as shard.json.
    let copy = tmp.path().join("shard-fifo");
    copy_dir(&shared.join("shards"), &copy);
    let sf = copy.join("0/shard.json");
    mkfifo(&sf);
    for args in [
        s(&["campaign", "status", &p(&copy.join("0"))]),
        merge(&copy, &tmp.path().join("m2")),
    ] {
        let err = fails(&args);
        assert_mentions(&err, &[&p(&sf), "a FIFO"]);
    }
    // A FIFO as a resumed campaign's record.
    let rec = shard_dir(0).join("runs").join(&a[0][0]).join("record.json");
    mkfifo(&rec);
    let err = fails(&s(&[
        "campaign",
        &p(&tmp.path().join("small.toml")),
        "--out",
        &p(&shard_dir(0)),
        "--shard",
        "0/2",
        "--quiet",
    ]));
    assert_mentions(&err, &[&p(&rec), "a FIFO"]);
    // A FIFO as summary.json, for the report.
    let one = tmp.path().join("one");
    ok(&s(&[
        "campaign",
        &p(&tmp.path().join("small.toml")),
        "--out",
        &p(&one),
        "--quiet",
    ]));
    mkfifo(&one.join("summary.json"));
    let err = fails(&s(&[
        "report",
        &p(&one),
        "--out",
        &p(&tmp.path().join("rep")),
    ]));
    assert_mentions(&err, &["summary.json", "a FIFO"]);
}

#[test]
fn rig_check_refuses_a_fifo_as_a_certificate() {
    let tmp = tempfile::tempdir().expect("tmp");
    let certs = tmp.path().join("certs");
    ok(&s(&["certs", "--out", &p(&certs)]));
    for f in ["pc.pem", "pi-key.pem"] {
        let d = tmp.path().join(f);
        copy_dir(&certs, &d);
        mkfifo(&d.join(f));
        let err = fails(&s(&["rig", "check", "pi-emulated", "--certs", &p(&d)]));
        assert!(
            err.contains(&p(&d.join(f))) && err.contains("a FIFO; expected a regular file"),
            "{err}"
        );
    }
}

#[test]
fn a_second_campaign_into_one_directory_is_refused_naming_the_holder() {
    let tmp = tempfile::tempdir().expect("tmp");
    // Long enough that the first is still sailing when the second starts: 30 runs of 50
    // loops on one job (each half a second or more here); it is killed as soon as the
    // second has been refused.
    let sc = scenario(
        tmp.path(),
        &SMALL
            .replace(
                "seeds = [1, 2]",
                "seeds = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]",
            )
            .replace("loops = 1", "loops = 50")
            .replace("time_limit_s = 150.0", "time_limit_s = 5000.0"),
    );
    let out = tmp.path().join("one");
    let args = s(&["campaign", &sc, "--out", &p(&out), "--jobs", "1", "--quiet"]);
    let mut first = Guard::spawn(sailbench(&args));
    let pid = first.0.as_ref().expect("child").id();
    let holder = format!("pid {pid} on host ");
    let lock = out.join("campaign.lock");
    let held = wait_for(T, || {
        std::fs::read_to_string(&lock)
            .ok()
            .filter(|t| t.contains(&holder))
    });
    assert!(
        held.is_some(),
        "the first campaign never took {}",
        lock.display()
    );
    let second = run(&args, T);
    let err = String::from_utf8_lossy(&second.stderr).into_owned();
    let still = first
        .0
        .as_mut()
        .expect("child")
        .try_wait()
        .expect("try_wait")
        .is_none();
    assert!(
        still,
        "the first campaign ended before the second was tried"
    );
    assert!(!second.status.success(), "{err}");
    assert_mentions(&err, &[&p(&out), "in use by another process", &holder]);
    // A killed holder does not block the next campaign: the lock goes with its process.
    drop(first);
    let out2 = ok(&s(&[
        "campaign",
        &sc,
        "--out",
        &p(&out),
        "--jobs",
        "1",
        "--quiet",
        "--max-runs",
        "1",
    ]));
    assert!(
        String::from_utf8_lossy(&out2.stderr).contains("1 runs sailed now"),
        "{}",
        String::from_utf8_lossy(&out2.stderr)
    );
}

#[test]
fn the_campaign_errors_say_what_is_really_wrong() {
    let tmp = tempfile::tempdir().expect("tmp");
    let (_, shared) = two_shards(tmp.path());
    // A record of a run the campaign does not have: no "doubled" run, no shard 2^64 - 1.
    let stray = shared.join("shards/0/runs/theta99_s1");
    copy_dir(
        &shared
            .join("shards/1/runs")
            .join(&assignment(&shared.join("shards"))[1][0]),
        &stray,
    );
    let err = fails(&s(&["campaign", "status", &p(&shared)]));
    assert_mentions(&err, &["theta99_s1", "no run of this campaign"]);
    assert!(
        !err.contains("doubled") && !err.contains("18446744073709551615"),
        "{err}"
    );
    std::fs::remove_dir_all(&stray).expect("rm");
    // A file where a shard directory is expected: not "no such directory".
    let file = tmp.path().join("small.toml");
    let err = fails(&s(&["campaign", "status", &p(&file)]));
    assert_mentions(&err, &[&p(&file), "not a directory"]);
    assert!(!err.contains("no such directory"), "{err}");
    let gone = tmp.path().join("gone");
    let err = fails(&s(&["campaign", "status", &p(&gone)]));
    assert_mentions(&err, &[&p(&gone), "No such file"]);
    // A run that cannot finish its loops in the time limit: no `total J NaN`.
    let mut cmd = sailbench(&s(&[
        "sail",
        "--theta",
        "40",
        "--loops",
        "31",
        "--time-limit-s",
        "900",
    ]));
    cmd.current_dir(repo_path("."));
    let out = Guard::spawn(cmd).wait_output(T);
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!text.contains("NaN"), "{text}");
    assert!(
        text.contains("no run finished its 31 loops within --time-limit-s 900"),
        "{text}"
    );
}
