//! A campaign in shards as a cluster sails it: `campaign --shard`, `campaign status`,
//! `campaign merge`, and the Kubernetes manifest's commands run here, one per index.

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use common::*;
use sailbench_params::testing::assert_mentions;

const T: Duration = Duration::from_secs(300);

/// Six runs of one loop; seed 2 at theta 40 loses its course controller at 5 s and does not
/// finish (a failed run, reported by the merge as by one machine).
const TINY: &str = "name = \"tiny\"\n[runs]\ntheta_deg = [40, 50]\nloops = 1\nseeds = [1, 2, 3]\n\
                    [stop]\ntime_limit_s = 150.0\n[outputs]\nseries_rate_hz = 1.0\n\
                    [[faults]]\nkind = \"kill_service\"\nservice = \"course\"\nat_s = 5.0\n\
                    only = { theta_deg = [40], seeds = [2] }\n";

fn scenario(dir: &Path, name: &str, body: &str) -> String {
    p(&write_file(dir, &format!("{name}.toml"), body))
}

pub(crate) fn ok(args: &[String]) -> std::process::Output {
    run_ok(args, T)
}

pub(crate) fn fails(args: &[String]) -> String {
    run_fails(args, T)
}

fn p(path: &Path) -> String {
    path.display().to_string()
}

/// A temporary directory with the TINY scenario in it and that scenario's campaign on one
/// machine in `one` of it: what the shards, merged, must give.
fn tiny_and_one_machine() -> (tempfile::TempDir, String, PathBuf) {
    let tmp = tempfile::tempdir().expect("tmp");
    let sc = scenario(tmp.path(), "tiny", TINY);
    let one = tmp.path().join("one");
    ok(&s(&["campaign", &sc, "--out", &p(&one), "--quiet"]));
    (tmp, sc, one)
}

/// The arguments of shard `shard` ("K/N") of the campaign of `sc` into `dir`.
fn shard_args(sc: &str, dir: &Path, shard: &str) -> Vec<String> {
    s(&[
        "campaign",
        sc,
        "--out",
        &p(dir),
        "--shard",
        shard,
        "--quiet",
    ])
}

/// The merged campaign `merged` holds what one machine wrote into `one`.
fn assert_same_campaign(merged: &Path, one: &Path) {
    for f in [
        "summary.json",
        "results.csv",
        "results.json",
        "campaign.json",
    ] {
        let (a, b) = (read_text(&merged.join(f)), read_text(&one.join(f)));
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
        serde_json::from_str(&read_text(&one.join("campaign.json"))).expect("json");
    for id in meta["runs"].as_array().expect("runs") {
        let id = id.as_str().expect("id");
        let rec = merged.join("runs").join(id).join("record.json");
        assert_eq!(
            read_text(&rec),
            read_text(&one.join("runs").join(id).join("record.json"))
        );
    }
}

#[test]
fn three_shards_merge_into_the_one_machine_campaign() {
    let (tmp, sc, one) = tiny_and_one_machine();
    let shared = tmp.path().join("shared");
    let shard = |k: usize| shared.join("shards").join(k.to_string());

    // Shard 0 only: the status shows it done and the others missing; a merge is refused.
    let out = ok(&shard_args(&sc, &shard(0), "0/3"));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_mentions(&err, &["shard 0/3", "2 runs sailed now"]);
    let status =
        String::from_utf8_lossy(&ok(&s(&["campaign", "status", &p(&shared)])).stdout).into_owned();
    assert!(
        status.contains("6 runs in 3 shards: 2 done, 0 failed, 4 missing"),
        "{status}"
    );
    assert_mentions(&status, &["1/3", "not started"]);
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
        let out = ok(&shard_args(&sc, &shard(k), &format!("{k}/3")));
        assert!(String::from_utf8_lossy(&out.stderr).contains("2 runs sailed now"));
    }
    let status =
        String::from_utf8_lossy(&ok(&s(&["campaign", "status", &p(&shared)])).stdout).into_owned();
    assert_mentions(
        &status,
        &[
            "6 runs in 3 shards: 5 done, 1 failed, 0 missing",
            "failed: theta40_s2 (shard 1/3)",
        ],
    );
    // A shard directory is that shard only.
    let err = fails(&s(&["campaign", &sc, "--out", &p(&shard(1)), "--quiet"]));
    assert_mentions(&err, &["shard.json", "--shard 1/3"]);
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
    assert_mentions(&err, &["3 shards merged", "failed: theta40_s2"]);
    assert_same_campaign(&shared, &one);
    let summary: serde_json::Value =
        serde_json::from_str(&read_text(&shared.join("summary.json"))).expect("json");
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
        ok(&shard_args(&sc, &dir(k), &format!("{k}/3")));
    }
    let merged = tmp.path().join("merged");
    let merge = |dirs: &[PathBuf]| {
        let mut a = s(&["campaign", "merge"]);
        a.extend(dirs.iter().map(|d| p(d)));
        a.extend(s(&["--out", &p(&merged)]));
        a
    };
    let shard_file: serde_json::Value =
        serde_json::from_str(&read_text(&dir(0).join("shard.json"))).expect("json");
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
    assert_mentions(
        &err,
        &[&format!("run {lost} is doubled"), "gives it to shard 1"],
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
    ok(&shard_args(&other, &foreign, "2/3"));
    let err = fails(&merge(&[dir(0), dir(1), foreign.clone()]));
    assert_mentions(&err, &[&p(&foreign), "fingerprint", "same scenario"]);
    assert!(!merged.join("summary.json").exists(), "nothing was merged");

    // Bad shard values.
    for (bad, says) in [
        ("3/3", &["--shard", "K = 3 is not below N = 3"]),
        ("x/y", &["--shard", "\"x\" is not a whole number"]),
        ("1/0", &["--shard", "N = 0"]),
        ("0/7", &["7 shards", "6 runs"]),
    ] {
        let err = fails(&s(&[
            "campaign",
            &sc,
            "--out",
            &p(&tmp.path().join("bad")),
            "--shard",
            bad,
        ]));
        for n in says {
            assert!(err.contains(n), "{bad}: {n:?} not in {err}");
        }
    }
    let err = fails(&s(&[
        "cluster",
        "slurm",
        &sc,
        "--out",
        &p(&tmp.path().join("slurm")),
        "--tasks",
        "0",
    ]));
    assert_mentions(&err, &["--tasks \"0\"", "1..=6"]);
}

pub(crate) fn copy_dir(from: &Path, to: &Path) {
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

/// The fields of the batch/v1 Job schema the manifest uses, with their types; any other
/// key is refused, as the API server refuses unknown fields in strict validation. (Parsed
/// for their names and types; not every field is looked at again.)
#[allow(dead_code)]
mod job_schema {
    use std::collections::BTreeMap;

    use serde::Deserialize;

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct Job {
        pub api_version: String,
        pub kind: String,
        pub metadata: ObjectMeta,
        pub spec: JobSpec,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct ObjectMeta {
        pub name: Option<String>,
        pub labels: Option<BTreeMap<String, String>>,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct JobSpec {
        pub completion_mode: Option<String>,
        pub completions: Option<i32>,
        pub parallelism: Option<i32>,
        pub backoff_limit: Option<i32>,
        pub backoff_limit_per_index: Option<i32>,
        pub max_failed_indexes: Option<i32>,
        pub template: PodTemplateSpec,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct PodTemplateSpec {
        pub metadata: Option<ObjectMeta>,
        pub spec: PodSpec,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct PodSpec {
        pub restart_policy: Option<String>,
        pub containers: Vec<Container>,
        pub volumes: Option<Vec<Volume>>,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct Container {
        pub name: String,
        pub image: Option<String>,
        pub command: Option<Vec<String>>,
        pub args: Option<Vec<String>>,
        pub resources: Option<ResourceRequirements>,
        pub volume_mounts: Option<Vec<VolumeMount>>,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct ResourceRequirements {
        /// Quantities are strings ("1", "500m").
        pub requests: Option<BTreeMap<String, String>>,
        pub limits: Option<BTreeMap<String, String>>,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct VolumeMount {
        pub name: String,
        pub mount_path: String,
        pub read_only: Option<bool>,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct Volume {
        pub name: String,
        pub persistent_volume_claim: Option<PvcSource>,
    }

    #[derive(Debug, Clone, Deserialize)]
    #[serde(rename_all = "camelCase", deny_unknown_fields)]
    pub struct PvcSource {
        pub claim_name: String,
        pub read_only: Option<bool>,
    }
}

/// A DNS-1123 label: what Job and container names must be.
fn dns_label(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 63
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-')
        && !s.starts_with('-')
        && !s.ends_with('-')
}

/// Runs a container's command here, with `env`, from `/` (no working directory to lean on).
fn run_container(c: &job_schema::Container, env: &[(&str, String)]) -> std::process::Output {
    let argv: Vec<String> = c
        .command
        .iter()
        .flatten()
        .chain(c.args.iter().flatten())
        .cloned()
        .collect();
    let mut cmd = Command::new(&argv[0]);
    cmd.args(&argv[1..]).current_dir("/");
    for (k, v) in env {
        cmd.env(k, v);
    }
    Guard::spawn(cmd).wait_output(T)
}

#[test]
fn the_kubernetes_indexed_job_sails_the_shards_and_its_merge_joins_them() {
    let (tmp, sc, one) = tiny_and_one_machine();
    let volume = tmp.path().join("volume");
    let out = volume.join("tiny");
    let manifest = tmp.path().join("campaign.yaml");
    let tasks = 4;
    ok(&s(&[
        "cluster",
        "k8s",
        &sc,
        "--out",
        &p(&out),
        "--mount",
        &p(&volume),
        "--tasks",
        &tasks.to_string(),
        "--image",
        "sailbench:test",
        "--sailbench",
        BIN,
        "--merge-wait-s",
        "60",
        "--manifest",
        &p(&manifest),
    ]));
    let text = read_text(&manifest);
    let docs: Vec<job_schema::Job> = serde_yaml::Deserializer::from_str(&text)
        .map(|d| serde::Deserialize::deserialize(d).expect("a batch/v1 Job"))
        .collect();
    assert_eq!(docs.len(), 2, "{text}");
    let (shards, merge) = (&docs[0], &docs[1]);
    for j in &docs {
        assert_eq!(
            (j.api_version.as_str(), j.kind.as_str()),
            ("batch/v1", "Job")
        );
        let name = j.metadata.name.as_deref().expect("name");
        assert!(dns_label(name), "{name}");
        let pod = &j.spec.template.spec;
        let volumes: Vec<&str> = pod
            .volumes
            .iter()
            .flatten()
            .map(|v| v.name.as_str())
            .collect();
        for c in &pod.containers {
            assert!(dns_label(&c.name), "{}", c.name);
            assert_eq!(c.image.as_deref(), Some("sailbench:test"));
            for m in c.volume_mounts.iter().flatten() {
                assert!(
                    volumes.contains(&m.name.as_str()),
                    "{} mounts no volume",
                    m.name
                );
                assert_eq!(m.mount_path, p(&volume));
            }
        }
        assert!(pod
            .volumes
            .iter()
            .flatten()
            .all(|v| v.persistent_volume_claim.is_some()));
    }
    // The indexed completion: one pod per index, each index retried on its own, which
    // the API requires restartPolicy Never for.
    let spec = &shards.spec;
    assert_eq!(spec.completion_mode.as_deref(), Some("Indexed"));
    assert_eq!(spec.completions, Some(tasks));
    assert!(spec.parallelism.is_some_and(|p| (1..=tasks).contains(&p)));
    assert!(spec.backoff_limit_per_index.is_some_and(|b| b >= 0));
    assert_eq!(
        spec.max_failed_indexes, None,
        "a failed index must not stop the others"
    );
    assert_eq!(spec.template.spec.restart_policy.as_deref(), Some("Never"));
    assert_eq!(merge.spec.completion_mode, None);
    assert_eq!(
        merge.spec.template.spec.restart_policy.as_deref(),
        Some("Never")
    );

    // The merge Job starts with the shards and waits for them.
    let merge_c = merge.spec.template.spec.containers[0].clone();
    let merging = std::thread::spawn(move || run_container(&merge_c, &[]));
    let shard_c = &shards.spec.template.spec.containers[0];
    let mut sizes = BTreeMap::new();
    for index in 0..tasks {
        let res = run_container(shard_c, &[("JOB_COMPLETION_INDEX", index.to_string())]);
        assert!(
            res.status.success(),
            "index {index}: {}",
            String::from_utf8_lossy(&res.stderr)
        );
        let sf: serde_json::Value =
            serde_json::from_str(&read_text(&out.join(format!("shards/{index}/shard.json"))))
                .expect("json");
        assert_eq!(sf["shard"]["index"], index);
        sizes.insert(
            index,
            sf["assignment"]["shards"][index as usize]
                .as_array()
                .map(Vec::len),
        );
    }
    let res = merging.join().expect("merge thread");
    let err = String::from_utf8_lossy(&res.stderr);
    assert!(err.contains("4 shards merged"), "{err}");
    assert_eq!(sizes.values().flatten().sum::<usize>(), 6, "{sizes:?}");
    assert_same_campaign(&out, &one);

    // Bad values are refused, naming them.
    let err = fails(&s(&[
        "cluster",
        "k8s",
        &sc,
        "--out",
        &p(&out),
        "--tasks",
        "0",
        "--image",
        "x",
    ]));
    assert_mentions(&err, &["--tasks", "1..=6"]);
    let err = fails(&s(&[
        "cluster", "k8s", &sc, "--out", "rel/dir", "--mount", "/v", "--tasks", "2", "--image", "x",
    ]));
    assert_mentions(&err, &["--out", "rel/dir"]);
}
