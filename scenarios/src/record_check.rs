//! The one check of a run's record against the plan, made wherever a record is read back:
//! on a resume ([`crate::campaign::run`]) and by `campaign status` and `campaign merge`
//! ([`crate::shard::survey`]). A record passes when
//!
//! - what the plan fixes for its id is what the record says: theta, seed, wind speed,
//!   motor duty and bound, at most the plan's loops, `finished` exactly when it sailed them
//!   all, its loops numbered 0, 1, ..., its sim time within the time limit;
//! - every number is finite and none is impossible (no negative energy, time or distance;
//!   no more loop time than sim time, no more stall time than sim time);
//! - what is derived agrees with what it is derived from, recomputed here: the total energy
//!   is the sum of the loops' energies, the energy per tack the mean of the tacks' energies,
//!   the tack count their number, the run's distance and stall time at least its loops', its
//!   stop reason one its loops and wall contacts allow.
//!
//! Sums are compared within [`SUM_TOLERANCE`] of the sum of the magnitudes added (plus
//! [`SUM_TOLERANCE`] in the unit itself): the report adds the same values in the same order,
//! so a record as written passes with room, while an edited total is off by far more.
//!
//! What this cannot see: a record forged consistently (every derived value recomputed by
//! the forger) passes, as a record carries no signature.

use sailbench_rigs::StopReason;

use crate::plan::RunSpec;
use crate::summary::RunResult;

/// The tolerance of a recomputed sum, relative to the magnitudes added (and absolute, in the
/// sum's unit, for sums near zero).
pub const SUM_TOLERANCE: f64 = 1e-9;

/// A value as an error shows it: -1e308 rather than its 309 digits.
fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-6..1e16).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn close(recorded: f64, recomputed: f64, magnitude: f64) -> bool {
    (recorded - recomputed).abs() <= SUM_TOLERANCE * (magnitude + 1.0)
}

/// Checks `r`, read back for the run `spec` of the plan; the reason it is refused, naming
/// the field, its value and what was expected.
pub fn check(r: &RunResult, spec: &RunSpec) -> Result<(), String> {
    let rec = &r.record;
    let plan = &spec.plan;
    if r.id != spec.id {
        return Err(format!("holds run {:?}, expected {:?}", r.id, spec.id));
    }
    // What the plan fixes for this id.
    if rec.theta_deg.to_bits() != spec.theta_deg.to_bits() {
        return Err(format!(
            "theta_deg {}: the plan sails run {} at theta {}",
            rec.theta_deg, spec.id, spec.theta_deg
        ));
    }
    if rec.seed != spec.seed {
        return Err(format!(
            "seed {}: the plan sails run {} with seed {}",
            rec.seed, spec.id, spec.seed
        ));
    }
    if r.wind_m_s.to_bits() != spec.wind_m_s.to_bits() {
        return Err(format!(
            "wind_m_s {}: the plan sails run {} in a wind of {} m/s",
            r.wind_m_s, spec.id, spec.wind_m_s
        ));
    }
    for (key, v, want) in [
        ("motor_duty", r.motor_duty, spec.motor_duty),
        ("motor_bound_deg", r.motor_bound_deg, spec.motor_bound_deg),
    ] {
        if v.map(f64::to_bits) != Some(want.to_bits()) {
            let v = v.map_or("missing".to_string(), |v| v.to_string());
            return Err(format!(
                "{key} {v}: the plan sails run {} with {key} {want}",
                spec.id
            ));
        }
    }
    let n = rec.loops.len();
    if n > plan.loops as usize {
        return Err(format!(
            "{n} loops: the plan sails run {} for {} loops",
            spec.id, plan.loops
        ));
    }
    if rec.finished != (n == plan.loops as usize) {
        return Err(format!(
            "finished {} with {n} of the plan's {} loops: expected finished {}",
            rec.finished, plan.loops, !rec.finished
        ));
    }
    // Every number finite and possible.
    let nonneg = |key: String, v: f64, unit: &str| {
        if v.is_finite() && v >= 0.0 {
            Ok(())
        } else {
            Err(format!(
                "{key} {}: expected a finite value >= 0 {unit}",
                num(v)
            ))
        }
    };
    nonneg("total_energy_j".into(), rec.total_energy_j, "J")?;
    nonneg(
        "tacking_energy_per_tack_j".into(),
        rec.tacking_energy_per_tack_j,
        "J",
    )?;
    nonneg("stall_time_s".into(), rec.stall_time_s, "s")?;
    nonneg("distance_m".into(), rec.distance_m, "m")?;
    nonneg("sim_s".into(), rec.sim_s, "s")?;
    for (i, e) in rec.tack_energies_j.iter().enumerate() {
        nonneg(format!("tack_energies_j[{i}]"), *e, "J")?;
    }
    for (i, l) in rec.loops.iter().enumerate() {
        if l.index as usize != i {
            return Err(format!("loops[{i}].index {}: expected {i}", l.index));
        }
        nonneg(format!("loops[{i}].time_s"), l.time_s, "s")?;
        nonneg(format!("loops[{i}].energy_j"), l.energy_j, "J")?;
        nonneg(format!("loops[{i}].stall_s"), l.stall_s, "s")?;
        nonneg(format!("loops[{i}].distance_m"), l.distance_m, "m")?;
        nonneg(format!("loops[{i}].motor_s"), l.motor_s, "s")?;
        nonneg(format!("loops[{i}].return_s"), l.return_s, "s")?;
        if l.theta_switches > l.tacks {
            return Err(format!(
                "loops[{i}].theta_switches {}: more than its {} tacks (a θ switch is one of them)",
                l.theta_switches, l.tacks
            ));
        }
        if l.return_s > l.time_s + SUM_TOLERANCE * (l.time_s + 1.0) {
            return Err(format!(
                "loops[{i}].return_s {}: more than the loop's time_s {}",
                num(l.return_s),
                num(l.time_s)
            ));
        }
    }
    // The logbook: every time and speed possible, every leeway finite.
    for (i, k) in rec.tack_log.iter().enumerate() {
        let key = |f: &str| format!("tack_log[{i}].{f}");
        for (f, v) in [
            ("start_s", k.start_s),
            ("entry_speed_m_s", k.entry_speed_m_s),
            ("min_speed_m_s", k.min_speed_m_s),
            ("irons_s", k.irons_s),
        ] {
            nonneg(key(f), v, "")?;
        }
        for (f, v) in [
            ("energy_j", k.energy_j),
            ("motor_s", k.motor_s),
            ("motor_off_speed_m_s", k.motor_off_speed_m_s),
            ("settle_s", k.settle_s),
        ] {
            if let Some(v) = v {
                nonneg(key(f), v, "")?;
            }
        }
        if !k.windward_m.is_finite() {
            return Err(format!(
                "{} {}: expected a finite value, m",
                key("windward_m"),
                k.windward_m
            ));
        }
    }
    for (i, l) in rec.legs.iter().enumerate() {
        let key = |f: &str| format!("legs[{i}].{f}");
        for (f, v) in [
            ("start_s", l.start_s),
            ("time_s", l.time_s),
            ("stall_s", l.stall_s),
            ("stop_s", l.stop_s),
        ] {
            nonneg(key(f), v, "s")?;
        }
        for (f, v) in [
            ("windward_m", Some(l.windward_m)),
            ("leeway_deg", l.leeway_deg),
        ] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(format!(
                    "{} {}: expected a finite value",
                    key(f),
                    v.unwrap_or(0.0)
                ));
            }
        }
    }
    // The run ends at the step past the time limit at the latest.
    let dt = spec.setup.physics.env.sim.dt_s;
    let limit = plan.time_limit_s + 2.0 * dt;
    if rec.sim_s > limit + SUM_TOLERANCE * (limit + 1.0) {
        return Err(format!(
            "sim_s {}: the plan stops run {} at its time limit of {} s (steps of {dt} s)",
            rec.sim_s, spec.id, plan.time_limit_s
        ));
    }
    // What is derived, recomputed.
    let sum = |v: &mut dyn Iterator<Item = f64>| -> (f64, f64) {
        v.fold((0.0, 0.0), |(s, m), x| (s + x, m + x.abs()))
    };
    let (e, mag) = sum(&mut rec.loops.iter().map(|l| l.energy_j));
    if !close(rec.total_energy_j, e, mag) {
        return Err(format!(
            "total_energy_j {}: the sum of its {n} loops' energy_j is {} (tolerance {} \
             relative)",
            num(rec.total_energy_j),
            num(e),
            SUM_TOLERANCE
        ));
    }
    let tacks = rec.tack_energies_j.len();
    if rec.tacks_completed as usize != tacks {
        return Err(format!(
            "tacks_completed {}: tack_energies_j lists {tacks} tacks",
            rec.tacks_completed
        ));
    }
    let (te, tmag) = sum(&mut rec.tack_energies_j.iter().copied());
    let mean = if tacks == 0 { 0.0 } else { te / tacks as f64 };
    if !close(rec.tacking_energy_per_tack_j, mean, tmag) {
        return Err(format!(
            "tacking_energy_per_tack_j {}: the mean of tack_energies_j is {mean}",
            rec.tacking_energy_per_tack_j
        ));
    }
    let (t, tm) = sum(&mut rec.loops.iter().map(|l| l.time_s));
    if t > rec.sim_s + SUM_TOLERANCE * (tm + 1.0) {
        return Err(format!(
            "sim_s {}: less than the {t} s its loops took",
            rec.sim_s
        ));
    }
    if rec.stall_time_s > rec.sim_s + SUM_TOLERANCE * (rec.sim_s + 1.0) {
        return Err(format!(
            "stall_time_s {}: more than its sim_s {}",
            rec.stall_time_s, rec.sim_s
        ));
    }
    for (key, total, (part, m)) in [
        (
            "distance_m",
            rec.distance_m,
            sum(&mut rec.loops.iter().map(|l| l.distance_m)),
        ),
        (
            "stall_time_s",
            rec.stall_time_s,
            sum(&mut rec.loops.iter().map(|l| l.stall_s)),
        ),
    ] {
        if part > total + SUM_TOLERANCE * (m + 1.0) {
            return Err(format!(
                "{key} {total}: less than the {part} of its loops together"
            ));
        }
    }
    let stop_ok = match rec.stop {
        StopReason::Done => rec.finished,
        StopReason::TimeLimit => !rec.finished,
        StopReason::LeftPool => rec.left_pool > 0,
        StopReason::Stalled => true,
    };
    if !stop_ok {
        return Err(format!(
            "stop {:?} with finished {} and left_pool {}: expected done only when every loop \
             was sailed, time_limit only when not, left_pool only after a wall contact",
            rec.stop, rec.finished, rec.left_pool
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_rigs::{LoopRecord, RunRecord};

    /// A campaign of two runs of three loops (theta 40 and 45, seed 2).
    fn spec(theta: f64) -> RunSpec {
        let tmp = tempfile::tempdir().unwrap();
        let p = tmp.path().join("s.toml");
        std::fs::write(
            &p,
            "name = \"s\"\n[runs]\ntheta_deg = [40, 45]\nloops = 3\nseeds = [2]\n\
             [stop]\ntime_limit_s = 300.0\n",
        )
        .unwrap();
        let c = crate::Campaign::load(&p).unwrap();
        c.runs.iter().find(|r| r.theta_deg == theta).unwrap()
    }

    /// The record a run of `spec` writes: every loop, two tacks.
    fn record(spec: &RunSpec) -> RunResult {
        let loops: Vec<LoopRecord> = (0..spec.plan.loops)
            .map(|i| LoopRecord {
                index: i,
                time_s: 60.0 + f64::from(i),
                energy_j: 400.1 + 3.3 * f64::from(i),
                tacks: 2,
                stall_s: 1.5,
                distance_m: 30.2,
                motor_s: 4.0,
                theta_switches: 1,
                return_s: 20.0,
                ..Default::default()
            })
            .collect();
        RunResult {
            id: spec.id.clone(),
            wind_m_s: spec.wind_m_s,
            motor_duty: Some(spec.motor_duty),
            motor_bound_deg: Some(spec.motor_bound_deg),
            record: RunRecord {
                theta_deg: spec.theta_deg,
                seed: spec.seed,
                total_energy_j: loops.iter().map(|l| l.energy_j).sum(),
                loops,
                tacking_energy_per_tack_j: 12.5,
                tack_energies_j: vec![10.0, 15.0],
                tacks_completed: 2,
                left_pool: 0,
                stall_time_s: 5.0,
                distance_m: 95.0,
                sim_s: 190.0,
                finished: true,
                stop: StopReason::Done,
                faults: Vec::new(),
                tack_log: vec![sailbench_rigs::TackRecord {
                    index: 0,
                    energy_j: Some(10.0),
                    loop_index: 0,
                    kind: sailbench_rigs::TurnKind::BeamReach,
                    to: sailbench_rigs::Side::Left,
                    start_s: 12.0,
                    entry_speed_m_s: 0.4,
                    motor_s: Some(2.0),
                    motor_off_speed_m_s: Some(0.3),
                    settle_s: None,
                    min_speed_m_s: 0.2,
                    windward_m: 0.5,
                    irons_s: 0.0,
                    in_irons: false,
                }],
                legs: vec![sailbench_rigs::LegRecord {
                    loop_index: 0,
                    leg: "BeamReach".into(),
                    start_s: 0.0,
                    time_s: 12.0,
                    windward_m: 0.0,
                    leeway_deg: Some(-3.0),
                    stall_s: 0.0,
                    stop_s: 0.5,
                    stop_events: 0,
                }],
            },
        }
    }

    #[test]
    fn a_record_as_written_passes_and_each_edit_is_refused_by_name() {
        let s = spec(40.0);
        let good = record(&s);
        assert_eq!(check(&good, &s), Ok(()));
        type Edit = Box<dyn Fn(&mut RunResult)>;
        let cases: Vec<(&str, Edit)> = vec![
            (
                "total_energy_j -1e308",
                Box::new(|r| r.record.total_energy_j = -1e308),
            ),
            (
                "total_energy_j 1300: the sum of its 3 loops' energy_j is 1210.2",
                Box::new(|r| r.record.total_energy_j = 1300.0),
            ),
            (
                "total_energy_j NaN: expected a finite value >= 0 J",
                Box::new(|r| r.record.total_energy_j = f64::NAN),
            ),
            (
                "loops[1].energy_j -5",
                Box::new(|r| r.record.loops[1].energy_j = -5.0),
            ),
            (
                "theta_deg 45: the plan sails run theta40_s2 at theta 40",
                Box::new(|r| r.record.theta_deg = 45.0),
            ),
            ("seed 3: the plan sails", Box::new(|r| r.record.seed = 3)),
            ("wind_m_s 2:", Box::new(|r| r.wind_m_s = 2.0)),
            ("motor_duty missing", Box::new(|r| r.motor_duty = None)),
            (
                "holds run \"theta45_s2\", expected \"theta40_s2\"",
                Box::new(|r| r.id = "theta45_s2".into()),
            ),
            (
                "4 loops: the plan sails run theta40_s2 for 3 loops",
                Box::new(|r| {
                    let mut l = r.record.loops[2].clone();
                    l.index = 3;
                    r.record.loops.push(l);
                }),
            ),
            (
                "finished false with 3 of the plan's 3 loops",
                Box::new(|r| {
                    r.record.finished = false;
                    r.record.stop = StopReason::TimeLimit;
                }),
            ),
            (
                "loops[2].index 7: expected 2",
                Box::new(|r| r.record.loops[2].index = 7),
            ),
            (
                "sim_s 400: the plan stops run theta40_s2 at its time limit of 300 s",
                Box::new(|r| r.record.sim_s = 400.0),
            ),
            (
                "sim_s 100: less than the 183 s its loops took",
                Box::new(|r| r.record.sim_s = 100.0),
            ),
            (
                "tacks_completed 5: tack_energies_j lists 2 tacks",
                Box::new(|r| r.record.tacks_completed = 5),
            ),
            (
                "tacking_energy_per_tack_j 1: the mean of tack_energies_j is 12.5",
                Box::new(|r| r.record.tacking_energy_per_tack_j = 1.0),
            ),
            (
                "distance_m 50: less than the",
                Box::new(|r| r.record.distance_m = 50.0),
            ),
            (
                "stall_time_s 1: less than the 4.5 of its loops",
                Box::new(|r| r.record.stall_time_s = 1.0),
            ),
            (
                "loops[0].theta_switches 3: more than its 2 tacks",
                Box::new(|r| r.record.loops[0].theta_switches = 3),
            ),
            (
                "loops[1].return_s 90: more than the loop's time_s 61",
                Box::new(|r| r.record.loops[1].return_s = 90.0),
            ),
            (
                "tack_log[0].settle_s -1: expected a finite value >= 0",
                Box::new(|r| r.record.tack_log[0].settle_s = Some(-1.0)),
            ),
            (
                "tack_log[0].windward_m inf: expected a finite value",
                Box::new(|r| r.record.tack_log[0].windward_m = f64::INFINITY),
            ),
            (
                "legs[0].leeway_deg NaN: expected a finite value",
                Box::new(|r| r.record.legs[0].leeway_deg = Some(f64::NAN)),
            ),
            (
                "legs[0].time_s -2: expected a finite value >= 0 s",
                Box::new(|r| r.record.legs[0].time_s = -2.0),
            ),
            (
                "stop LeftPool with finished true and left_pool 0",
                Box::new(|r| r.record.stop = StopReason::LeftPool),
            ),
        ];
        for (says, edit) in cases {
            let mut r = good.clone();
            edit(&mut r);
            let e = check(&r, &s).expect_err(says);
            assert!(e.contains(says), "{says}: {e}");
        }
        // A θ 45 record relabelled as the θ 40 run: its theta gives it away.
        let mut moved = record(&spec(45.0));
        moved.id = s.id.clone();
        let e = check(&moved, &s).unwrap_err();
        assert!(e.contains("theta_deg 45"), "{e}");
    }

    #[test]
    fn sums_are_compared_within_the_stated_tolerance() {
        let s = spec(40.0);
        let mut r = record(&s);
        let total = r.record.total_energy_j;
        r.record.total_energy_j = total * (1.0 + SUM_TOLERANCE / 10.0);
        assert_eq!(check(&r, &s), Ok(()), "a rounding off is no edit");
        r.record.total_energy_j = total * (1.0 + SUM_TOLERANCE * 10.0);
        assert!(check(&r, &s).is_err(), "ten times the tolerance is");
        // An unfinished run: fewer loops, stopped by the time limit.
        let mut r = record(&s);
        r.record.loops.pop();
        r.record.total_energy_j = r.record.loops.iter().map(|l| l.energy_j).sum();
        r.record.finished = false;
        r.record.stop = StopReason::TimeLimit;
        r.record.sim_s = 300.0;
        assert_eq!(check(&r, &s), Ok(()));
    }
}
