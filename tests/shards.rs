//! A campaign in shards as a cluster sails it: `campaign --shard`, `campaign status`,
//! `campaign merge`.

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;

const T: Duration = Duration::from_secs(300);

/// Six runs of one loop; seed 2 at theta 40 loses its rudder and does not finish (a failed
/// run, reported by the merge as by one machine).
const TINY: &str = "name = \"tiny\"\n[runs]\ntheta_deg = [40, 50]\nloops = 1\nseeds = [1, 2, 3]\n\
                    [stop]\ntime_limit_s = 150.0\n[outputs]\nseries_rate_hz = 1.0\n\
                    [[faults]]\nkind = \"kill_service\"\nservice = \"rudder\"\nat_s = 5.0\n\
                    only = { theta_deg = [40], seeds = [2] }\n";

fn scenario(dir: &Path, name: &str, body: &str) -> String {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, body).expect("write scenario");
    p.display().to_string()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn ok(args: &[String]) -> std::process::Output {
    let out = run(args, T);
    assert!(
        out.status.success(),
        "sailbench {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn fails(args: &[String]) -> String {
    let out = run(args, T);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "sailbench {}: {err}", args.join(" "));
    err
}

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// The one-machine campaign of `sc` into `dir`.
fn one_machine(sc: &str, dir: &Path) {
    ok(&s(&["campaign", sc, "--out", &p(dir), "--quiet"]));
}

/// The merged campaign `merged` holds what one machine wrote into `one`.
fn assert_same_campaign(merged: &Path, one: &Path) {
    for f in [
        "summary.json",
        "results.csv",
        "results.json",
        "campaign.json",
    ] {
        let (a, b) = (read(&merged.join(f)), read(&one.join(f)));
        let (a, b) = if f == "campaign.json" {
            // The scenario's path is the only field that may differ.
            let strip = |t: &str| {
                let mut v: serde_json::Value = serde_json::from_str(t).expect("json");
                v["file"] = serde_json::Value::Null;
                v
            };
            (strip(&a).to_string(), strip(&b).to_string())
        } else {
            (a, b)
        };
        assert_eq!(a, b, "{f} of the merge differs from one machine's");
    }
    let meta: serde_json::Value =
        serde_json::from_str(&read(&one.join("campaign.json"))).expect("json");
    for id in meta["runs"].as_array().expect("runs") {
        let id = id.as_str().expect("id");
        let rec = merged.join("runs").join(id).join("record.json");
        assert_eq!(
            read(&rec),
            read(&one.join("runs").join(id).join("record.json"))
        );
    }
}

#[test]
fn three_shards_merge_into_the_one_machine_campaign() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), "tiny", TINY);
    let one = tmp.path().join("one");
    one_machine(&sc, &one);
    let shared = tmp.path().join("shared");
    let shard = |k: usize| shared.join("shards").join(k.to_string());

    // Shard 0 only: the status shows it done and the others missing; a merge is refused.
    let out = ok(&s(&[
        "campaign",
        &sc,
        "--out",
        &p(&shard(0)),
        "--shard",
        "0/3",
        "--quiet",
    ]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("shard 0/3") && err.contains("2 runs sailed now"),
        "{err}"
    );
    let status =
        String::from_utf8_lossy(&ok(&s(&["campaign", "status", &p(&shared)])).stdout).into_owned();
    assert!(
        status.contains("6 runs in 3 shards: 2 done, 0 failed, 4 missing"),
        "{status}"
    );
    assert!(
        status.contains("1/3") && status.contains("not started"),
        "{status}"
    );
    let err = fails(&s(&[
        "campaign",
        "merge",
        &p(&shared),
        "--out",
        &p(&shared),
    ]));
    assert!(err.contains("4 of 6 runs missing"), "{err}");

    // The other two: the failed run in shard 1 neither fails its task nor stops it.
    for k in [1, 2] {
        let out = ok(&s(&[
            "campaign",
            &sc,
            "--out",
            &p(&shard(k)),
            "--shard",
            &format!("{k}/3"),
            "--quiet",
        ]));
        assert!(String::from_utf8_lossy(&out.stderr).contains("2 runs sailed now"));
    }
    let status =
        String::from_utf8_lossy(&ok(&s(&["campaign", "status", &p(&shared)])).stdout).into_owned();
    assert!(
        status.contains("6 runs in 3 shards: 5 done, 1 failed, 0 missing")
            && status.contains("failed: theta40_s2 (shard 1/3)"),
        "{status}"
    );
    // A shard directory is that shard only.
    let err = fails(&s(&["campaign", &sc, "--out", &p(&shard(1)), "--quiet"]));
    assert!(
        err.contains("shard.json") && err.contains("--shard 1/3"),
        "{err}"
    );
    let err = fails(&s(&[
        "campaign",
        &sc,
        "--out",
        &p(&shard(1)),
        "--shard",
        "2/3",
    ]));
    assert!(
        err.contains("is shard 1/3 of the campaign, not 2/3"),
        "{err}"
    );

    let out = ok(&s(&[
        "campaign",
        "merge",
        &p(&shared),
        "--out",
        &p(&shared),
    ]));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("3 shards merged") && err.contains("failed: theta40_s2"),
        "{err}"
    );
    assert_same_campaign(&shared, &one);
    let summary: serde_json::Value =
        serde_json::from_str(&read(&shared.join("summary.json"))).expect("json");
    assert_eq!(summary["failed"][0]["id"], "theta40_s2", "{summary}");
    // The merged directory is a campaign directory: the report reads it.
    let out = ok(&s(&[
        "report",
        &p(&shared),
        "--out",
        &p(&tmp.path().join("rep")),
    ]));
    assert!(String::from_utf8_lossy(&out.stdout).contains("| 40 |"));
}

#[test]
fn merges_that_would_lose_or_double_runs_are_refused() {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), "tiny", TINY);
    let dir = |k: usize| tmp.path().join(format!("s{k}"));
    for k in 0..3 {
        ok(&s(&[
            "campaign",
            &sc,
            "--out",
            &p(&dir(k)),
            "--shard",
            &format!("{k}/3"),
            "--quiet",
        ]));
    }
    let merged = tmp.path().join("merged");
    let merge = |dirs: &[PathBuf]| {
        let mut a = s(&["campaign", "merge"]);
        a.extend(dirs.iter().map(|d| p(d)));
        a.extend(s(&["--out", &p(&merged)]));
        a
    };
    let shard_file: serde_json::Value =
        serde_json::from_str(&read(&dir(0).join("shard.json"))).expect("json");
    let owed = |k: usize| -> Vec<String> {
        shard_file["assignment"]["shards"][k]
            .as_array()
            .expect("runs")
            .iter()
            .map(|v| v.as_str().expect("id").to_string())
            .collect()
    };

    // A missing shard: each of its runs is named with the shard that owed it.
    let err = fails(&merge(&[dir(0), dir(1)]));
    assert!(err.contains("2 of 6 runs missing"), "{err}");
    for id in owed(2) {
        assert!(
            err.contains(&format!("{id}: owed by shard 2/3")),
            "{id}: {err}"
        );
    }
    // A run missing from a shard that is there.
    let lost = &owed(1)[0];
    let lost_dir = tmp.path().join("lost");
    copy_dir(&dir(1), &lost_dir);
    std::fs::remove_dir_all(lost_dir.join("runs").join(lost)).expect("rm");
    let err = fails(&merge(&[dir(0), lost_dir.clone(), dir(2)]));
    assert!(
        err.contains(&format!(
            "{lost}: owed by shard 1/3 ({}",
            lost_dir.display()
        )),
        "{err}"
    );

    // A doubled run: a record of shard 1's run in shard 0's directory too.
    let doubled = tmp.path().join("doubled");
    copy_dir(&dir(0), &doubled);
    copy_dir(
        &dir(1).join("runs").join(lost),
        &doubled.join("runs").join(lost),
    );
    let err = fails(&merge(&[doubled, dir(1), dir(2)]));
    assert!(
        err.contains(&format!("run {lost} is doubled")) && err.contains("gives it to shard 1"),
        "{err}"
    );
    // The same shard twice.
    let err = fails(&merge(&[dir(0), dir(1), dir(2), dir(1)]));
    assert!(err.contains("shard 1/3 is given twice"), "{err}");

    // A shard of another campaign: same runs, other stop rule.
    let other = scenario(
        tmp.path(),
        "other",
        &TINY.replace("time_limit_s = 150.0", "time_limit_s = 140.0"),
    );
    let foreign = tmp.path().join("foreign");
    ok(&s(&[
        "campaign",
        &other,
        "--out",
        &p(&foreign),
        "--shard",
        "2/3",
        "--quiet",
    ]));
    let err = fails(&merge(&[dir(0), dir(1), foreign.clone()]));
    assert!(
        err.contains(&p(&foreign)) && err.contains("fingerprint") && err.contains("same scenario"),
        "{err}"
    );
    assert!(!merged.join("summary.json").exists(), "nothing was merged");

    // Bad shard values.
    for (bad, says) in [
        ("3/3", "K = 3 is not below N = 3"),
        ("x/y", "\"x\" is not a whole number"),
        ("1/0", "N = 0"),
    ] {
        let err = fails(&s(&[
            "campaign",
            &sc,
            "--out",
            &p(&tmp.path().join("bad")),
            "--shard",
            bad,
        ]));
        assert!(
            err.contains("--shard") && err.contains(says),
            "{bad}: {err}"
        );
    }
    let err = fails(&s(&[
        "campaign",
        &sc,
        "--out",
        &p(&tmp.path().join("bad")),
        "--shard",
        "0/7",
    ]));
    assert!(err.contains("7 shards") && err.contains("6 runs"), "{err}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir").flatten() {
        let dst = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), &dst).expect("copy");
        }
    }
}
