//! `sailbench sail`'s runs: one run per θ and seed through [`sail_run`] on one layout (the
//! emulated bench in this process, with a recorder and a live view if asked, or every
//! service its own process), where each run's recording goes, and the table of the runs.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use crate::pace::Pacer;
use sailbench_bus::{Bus, Node, Service};
use sailbench_recorder::live::LiveServer;
use sailbench_rigs::{EmulationSetup, Layout, RunPlan, RunRecord, SailError};

use crate::{recording_name, sail_run, ProcessSettings, RunEnv};

/// The runs of one `sail`: their layout and plan, and what goes with each run.
#[derive(Debug)]
pub struct Sweep<'a> {
    /// Where the services run.
    pub layout: Layout,
    /// Loops and time limit of every run.
    pub plan: RunPlan,
    /// `--record`: one MCAP file for a single run, else a directory of one per run.
    pub record: Option<&'a Path>,
    /// The processes of a process layout.
    pub processes: ProcessSettings,
    /// Set from outside (a signal) to stop the run between two steps.
    pub stop: Option<Arc<AtomicBool>>,
    /// The live view each run is streamed to, and its speed against real time.
    pub live: Option<(&'a LiveServer, f64)>,
}

impl Sweep<'_> {
    /// Where the run at `theta` and `seed` is recorded: the `--record` file itself for a
    /// single run into a path that is no directory, else `theta<θ>-seed<s>.mcap` in that
    /// directory (made if missing).
    pub fn recording_of(
        &self,
        several: bool,
        theta: f64,
        seed: u64,
    ) -> Result<Option<PathBuf>, SailError> {
        let Some(p) = self.record else {
            return Ok(None);
        };
        if several || p.is_dir() {
            std::fs::create_dir_all(p).map_err(|e| {
                SailError::Setup(format!(
                    "--record {}: cannot create the directory: {e}",
                    p.display()
                ))
            })?;
            Ok(Some(p.join(recording_name(theta, seed))))
        } else {
            Ok(Some(p.to_path_buf()))
        }
    }

    /// Sails one run of `setup`, recorded to `mcap` if given, with `wall_clock_start_unix_ns`
    /// noted in the recording.
    pub fn sail(
        &self,
        setup: &EmulationSetup,
        mcap: Option<&Path>,
        wall_clock_start_unix_ns: u64,
    ) -> Result<RunRecord, SailError> {
        if self.live.is_some() && !self.layout.in_process() {
            return Err(SailError::Setup(
                "--live streams a run in this process: use it with the in-process backend".into(),
            ));
        }
        let mut env = RunEnv {
            processes: self.processes.clone(),
            mcap: mcap.map(Path::to_path_buf),
            wall_clock_start_unix_ns: mcap.map(|_| wall_clock_start_unix_ns),
            stop: self.stop.clone(),
            ..RunEnv::default()
        };
        if let Some((server, speed)) = self.live {
            env.members.push(Box::new(move |bus: &Bus| {
                let node = Node::new(bus, "live")?;
                let svc = server
                    .service(&node)
                    .map_err(|e| SailError::Setup(format!("live view: {e}")))?;
                Ok((node, Box::new(svc) as Box<dyn Service>))
            }));
            let mut pacer =
                Pacer::new(speed).map_err(|e| SailError::Setup(format!("--live-speed: {e}")))?;
            env.after_step = Some(Box::new(move |ctx| pacer.pace(ctx.now_ns)));
        }
        Ok(sail_run(&self.layout, setup, &self.plan, &mut env)?.record)
    }
}

/// The mean of `v`; NaN of nothing.
fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// The table `sail` prints: per θ (in `thetas`' order) the runs, how many finished, the mean
/// total energy of the finished runs, energy per loop, tacking energy per tack, loop time and
/// tacks, and beside them `paper(θ)` (total, per loop, per tack) where a reference has that θ.
pub fn table(
    runs: &[RunRecord],
    thetas: &[f64],
    plan: &RunPlan,
    paper: impl Fn(f64) -> Option<[f64; 3]>,
) -> String {
    let mut out = format!(
        "{:>5} {:>5} {:>9} {:>10} {:>10} {:>9} {:>9} {:>6}   {:>10} {:>10} {:>10}\n",
        "theta",
        "runs",
        "finished",
        "total J",
        "J/loop",
        "tack J",
        "loop s",
        "tacks",
        "paper tot",
        "paper J/l",
        "paper tack"
    );
    for &theta in thetas {
        let rs: Vec<&RunRecord> = runs.iter().filter(|r| r.theta_deg == theta).collect();
        let of_loops = |f: fn(&sailbench_rigs::LoopRecord) -> f64| -> Vec<f64> {
            rs.iter().flat_map(|r| r.loops.iter().map(f)).collect()
        };
        let per_loop = of_loops(|l| l.energy_j);
        let loop_s = of_loops(|l| l.time_s);
        let tacks = of_loops(|l| f64::from(l.tacks));
        let total: Vec<f64> = rs
            .iter()
            .filter(|r| r.finished)
            .map(|r| r.total_energy_j)
            .collect();
        let tack_j: Vec<f64> = rs.iter().map(|r| r.tacking_energy_per_tack_j).collect();
        let paper = paper(theta);
        let p = |i: usize| paper.map_or("-".to_string(), |x| format!("{:.1}", x[i]));
        // The total counts the runs that sailed every loop; none did: no mean (not NaN).
        let total_j = if total.is_empty() {
            "-".to_string()
        } else {
            format!("{:.1}", mean(&total))
        };
        out += &format!(
            "{:>5} {:>5} {:>9} {:>10} {:>10.1} {:>9.2} {:>9.1} {:>6.1}   {:>10} {:>10} {:>10}\n",
            theta,
            rs.len(),
            rs.iter().filter(|r| r.finished).count(),
            total_j,
            mean(&per_loop),
            mean(&tack_j),
            mean(&loop_s),
            mean(&tacks),
            p(0),
            p(1),
            p(2),
        );
        if total.is_empty() && !rs.is_empty() {
            let most = rs.iter().map(|r| r.loops.len()).max().unwrap_or(0);
            out += &format!(
                "      theta {theta}: no run finished its {} loops within --time-limit-s {} (at \
                 most {most} loops sailed); total J counts finished runs only: raise \
                 --time-limit-s or lower --loops\n",
                plan.loops, plan.time_limit_s
            );
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(theta: f64, finished: bool, loops: &[(f64, f64, u32)]) -> RunRecord {
        RunRecord {
            theta_deg: theta,
            seed: 1,
            loops: loops
                .iter()
                .enumerate()
                .map(
                    |(i, &(energy_j, time_s, tacks))| sailbench_rigs::LoopRecord {
                        index: i as u32,
                        time_s,
                        energy_j,
                        tacks,
                        stall_s: 0.0,
                        distance_m: 0.0,
                        motor_s: 0.0,
                        ..Default::default()
                    },
                )
                .collect(),
            total_energy_j: loops.iter().map(|l| l.0).sum(),
            tacking_energy_per_tack_j: 2.0,
            tack_energies_j: Vec::new(),
            tacks_completed: 0,
            left_pool: 0,
            stall_time_s: 0.0,
            distance_m: 0.0,
            sim_s: 0.0,
            finished,
            stop: sailbench_rigs::StopReason::Done,
            faults: Vec::new(),
            tack_log: Vec::new(),
            legs: Vec::new(),
        }
    }

    #[test]
    fn the_table_gives_each_theta_its_means_and_the_paper_beside_them() {
        let runs = [
            record(40.0, true, &[(100.0, 50.0, 4), (110.0, 60.0, 5)]),
            record(40.0, true, &[(90.0, 40.0, 4), (100.0, 50.0, 4)]),
            record(55.0, false, &[(120.0, 70.0, 6)]),
        ];
        let plan = RunPlan::new(2, 900.0);
        let t = table(&runs, &[40.0, 55.0], &plan, |th| {
            (th == 40.0).then_some([1000.0, 200.0, 3.5])
        });
        let lines: Vec<&str> = t.lines().collect();
        assert!(lines[0].starts_with("theta"), "{t}");
        let row40: Vec<&str> = lines[1].split_whitespace().collect();
        // theta, runs, finished, total (mean of 210 and 190), J/loop (mean of four loops),
        // tack J, loop s, tacks, then the paper's three.
        assert_eq!(
            row40,
            ["40", "2", "2", "200.0", "100.0", "2.00", "50.0", "4.2", "1000.0", "200.0", "3.5"],
            "{t}"
        );
        let row55: Vec<&str> = lines[2].split_whitespace().collect();
        assert_eq!(&row55[..4], ["55", "1", "0", "-"], "{t}");
        assert_eq!(&row55[8..], ["-", "-", "-"], "{t}");
        assert!(
            lines[3].contains("theta 55: no run finished its 2 loops")
                && lines[3].contains("at most 1 loops sailed"),
            "{t}"
        );
        assert_eq!(lines.len(), 4, "{t}");
    }

    #[test]
    fn a_recording_is_the_file_for_one_run_and_a_file_per_run_in_a_directory() {
        let dir = tempfile::tempdir().expect("dir");
        let file = dir.path().join("one.mcap");
        let mut sweep = Sweep {
            layout: Layout::in_process_of(sailbench_rigs::EMULATED_BENCH).expect("layout"),
            plan: RunPlan::new(1, 10.0),
            record: None,
            processes: ProcessSettings::default(),
            stop: None,
            live: None,
        };
        assert_eq!(sweep.recording_of(true, 40.0, 1).expect("none"), None);
        sweep.record = Some(&file);
        assert_eq!(
            sweep.recording_of(false, 40.0, 1).expect("file"),
            Some(file.clone())
        );
        let many = dir.path().join("runs");
        sweep.record = Some(&many);
        let p = sweep.recording_of(true, 45.0, 3).expect("in the directory");
        assert_eq!(p, Some(many.join(recording_name(45.0, 3))));
        assert!(many.is_dir());
    }
}
