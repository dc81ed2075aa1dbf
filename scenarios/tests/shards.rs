//! Shards through the library: split, sailed, surveyed and merged; a run that left no
//! record is reported by the merge as by one machine.

use std::path::Path;

use sailbench_scenarios::campaign::{self, Options};
use sailbench_scenarios::shard::{self, expected_sim_s, Shard};
use sailbench_scenarios::Campaign;

fn tiny(dir: &Path) -> Campaign {
    let p = dir.join("tiny.toml");
    std::fs::write(
        &p,
        "name = \"tiny\"\n[runs]\ntheta_deg = [40, 50]\nloops = 1\nseeds = [1, 2]\n\
         [stop]\ntime_limit_s = 150.0\n[outputs]\nseries = false\nrecord = false\n",
    )
    .expect("scenario");
    Campaign::load(&p).expect("loads")
}

fn opts(shard: Option<Shard>) -> Options {
    Options {
        jobs: 2,
        shard,
        ..Options::default()
    }
}

#[test]
fn the_expected_time_of_a_paper_run_is_near_what_it_sails() {
    let tmp = tempfile::tempdir().expect("tmp");
    let c = tiny(tmp.path());
    let one = tmp.path().join("one");
    let o = campaign::run(&c, &one, opts(None)).expect("campaign");
    for (spec, r) in c.runs.iter().zip(&o.results) {
        let (e, sailed) = (expected_sim_s(&spec), r.record.sim_s);
        assert!(
            (e - sailed).abs() < 0.25 * sailed,
            "{}: expected {e:.1} s, sailed {sailed:.1} s",
            spec.id
        );
    }
}

#[test]
fn a_merge_reports_a_run_without_a_record_as_one_machine_does() {
    let tmp = tempfile::tempdir().expect("tmp");
    let c = tiny(tmp.path());
    let one = tmp.path().join("one");
    campaign::run(&c, &one, opts(None)).expect("campaign");
    let shared = tmp.path().join("shared");
    for index in 0..2 {
        let dir = shared.join("shards").join(index.to_string());
        let o = campaign::run(&c, &dir, opts(Some(Shard { index, count: 2 }))).expect("shard");
        assert_eq!(o.results.len(), 2, "two runs per shard");
    }
    let s = shard::status(std::slice::from_ref(&shared)).expect("status");
    assert_eq!((s.done(), s.failed(), s.missing().len()), (4, 0, 0));

    // One run of shard 1 failed without a record, as a crash of its rig would leave it.
    let failed = s.assignment.shards[1][0].clone();
    let run = shared.join("shards/1/runs").join(&failed);
    std::fs::remove_file(run.join("record.json")).expect("rm");
    std::fs::write(run.join("error.txt"), "the rig broke").expect("error.txt");
    let m = shard::merge(&[shared.join("shards")], &shared).expect("merge");
    assert_eq!((m.shards, m.results), (2, 3));
    assert_eq!(m.errors.len(), 1);
    assert_eq!(m.summary.failed[0].id, failed);
    assert_eq!(m.summary.failed[0].reason, "the rig broke");
    assert_eq!(m.summary.runs, 4);
    assert!(shared.join("runs").join(&failed).join("error.txt").exists());

    // What one machine writes with the same failure: its results without that run.
    let results: Vec<_> = (0..c.runs.len())
        .filter_map(|i| campaign::read_result(&one, &c.runs.id(i).expect("id")).expect("read"))
        .filter(|r| r.id != failed)
        .collect();
    let alone = tmp.path().join("alone");
    std::fs::create_dir_all(&alone).expect("mkdir");
    let summary =
        campaign::write_outputs(&alone, "tiny", &results, &m.errors, false).expect("outputs");
    assert_eq!(summary, m.summary);
    for f in ["summary.json", "results.csv", "results.json"] {
        assert_eq!(
            std::fs::read(shared.join(f)).expect(f),
            std::fs::read(alone.join(f)).expect(f),
            "{f}"
        );
    }
}
