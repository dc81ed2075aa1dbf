//! `sailbench bench`: the benchmarks of `sailbench-bench` (and the campaign's of
//! `sailbench-studies`), each against a baseline measured in the same run.

use anyhow::Context as _;
use clap::{Args, Subcommand};
use sailbench_bench::{
    bus::BusBench, links::LinksBench, physics::PhysicsBench, record::RecordBench, rt::RtBench,
};

/// `sailbench bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub what: BenchWhat,
}

/// What to benchmark.
#[derive(Subcommand, Debug)]
pub enum BenchWhat {
    /// Bus latency p50/p99 and messages per second per backend, raw baselines, lockstep tick.
    Bus(BusBench),
    /// Steps per second of the physics plus emulated sensors, in one process.
    Physics(PhysicsBench),
    /// Real-time factor of the paper campaign in one process and of a run over iceoryx2.
    Campaign(super::bench_campaign::CampaignBench),
    /// What recording every topic to MCAP costs a run, against the same run unrecorded.
    Record(RecordBench),
    /// Loop jitter of the real-time scheduler at a fixed rate, against a plain sleep loop.
    Rt(RtBench),
    /// zenoh's tcp/, tls/ and quic/ links: round trip and a lockstep pattern, against tcp/.
    Links(LinksBench),
}

pub fn bench(a: BenchArgs) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    match a.what {
        BenchWhat::Bus(b) => {
            let exe = std::env::current_exe().context("cannot find the sailbench executable")?;
            sailbench_bench::bus::bus_bench(&b, &exe, &mut out)
        }
        BenchWhat::Physics(b) => sailbench_bench::physics::physics_bench(&b, &mut out),
        BenchWhat::Campaign(b) => super::bench_campaign::campaign_bench(&b),
        BenchWhat::Record(b) => sailbench_bench::record::record_bench(&b, &mut out),
        BenchWhat::Rt(b) => sailbench_bench::rt::rt_bench(&b, &mut out),
        BenchWhat::Links(b) => {
            sailbench_bench::links::links_bench(&b, &mut out, &mut std::io::stderr())
        }
    }
}
