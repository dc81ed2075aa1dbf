//! The boat's masthead wind vane, emulated: the apparent wind angle of the physics' true
//! wind and the boat's motion, through the vane's lag and noise, on `sensors/wind_vane`.

use sailbench_bus::{BusError, Node, Publisher, Service, ServiceError, StepCtx, Subscriber};
use sailbench_bus_schema::{Header, TruePose, TrueWind, WindVaneAngle, POSE, WIND, WIND_VANE};
use sailbench_sensors::wind_vane::{apparent_wind_dir, WindVane, WindVaneParams};

/// The wind vane on the bus.
#[derive(Debug)]
pub struct WindVaneService {
    pose: Subscriber<TruePose>,
    wind: Subscriber<TrueWind>,
    out: Publisher<WindVaneAngle>,
    vane: WindVane,
}

impl WindVaneService {
    /// A vane on `node`.
    pub fn new(node: &Node, params: WindVaneParams, seed: u64) -> Result<Self, BusError> {
        Ok(Self {
            pose: node.subscriber(POSE)?,
            wind: node.subscriber(WIND)?,
            out: node.publisher(WIND_VANE)?,
            vane: WindVane::new(params, seed),
        })
    }
}

impl Service for WindVaneService {
    fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
        let now = ctx.now_ns;
        // The physics publishes both every step: the pair of one step.
        let (Some(p), Some(w)) = (self.pose.latest(now)?, self.wind.latest(now)?) else {
            return Ok(());
        };
        let apparent = apparent_wind_dir(
            f64::from(w.speed_m_s),
            f64::from(w.from_deg),
            p.heading_deg,
            p.surge_m_s,
            p.sway_m_s,
        );
        if let Some(angle) = self.vane.step_toward(now, apparent) {
            self.out.publish(
                now,
                WindVaneAngle {
                    header: Header::at(now),
                    angle_deg: angle as f32,
                },
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ActuatorService, PhysicsService};
    use sailbench_bus::lockstep::{run_in_thread, InThread};
    use sailbench_bus::Bus;
    use sailbench_bus_schema::{RudderCommand, SailCommand, RUDDER_CMD, SAIL_CMD};
    use sailbench_geometry::angle::wrap180;
    use sailbench_physics::{BoatState, Params};
    use sailbench_sensors::{SensorsParams, ShippedFile};
    use std::sync::{Arc, Mutex};

    /// Holds the rudder over and the sail eased (the boat circles, so the apparent wind
    /// goes all round), and keeps what the physics and the vane publish.
    struct Helm {
        rudder: Publisher<RudderCommand>,
        sail: Publisher<SailCommand>,
        pose: Subscriber<TruePose>,
        wind: Subscriber<TrueWind>,
        vane: Subscriber<WindVaneAngle>,
        seen: Arc<Mutex<Seen>>,
    }

    #[derive(Default)]
    struct Seen {
        /// The physics' apparent wind angle by the time of its pose and wind.
        truth: Vec<(u64, f64)>,
        /// The vane's readings.
        vane: Vec<(u64, f64)>,
    }

    impl Service for Helm {
        fn step(&mut self, ctx: &StepCtx) -> Result<(), ServiceError> {
            let now = ctx.now_ns;
            self.rudder.publish(
                now,
                RudderCommand {
                    header: Header::at(now),
                    left_deg: -25.0,
                    right_deg: -25.0,
                },
            )?;
            self.sail.publish(
                now,
                SailCommand {
                    header: Header::at(now),
                    angle_deg: 40.0,
                },
            )?;
            let mut seen = self.seen.lock().expect("the test's record");
            if let (Some(p), Some(w)) = (self.pose.latest(now)?, self.wind.latest(now)?) {
                // The same apparent wind reckoned in the pool frame: the air's velocity less
                // the boat's, the direction it comes from less the heading.
                let (h, f) = (
                    p.heading_deg.to_radians(),
                    f64::from(w.from_deg).to_radians(),
                );
                let speed = f64::from(w.speed_m_s);
                let boat_x = p.surge_m_s * h.sin() + p.sway_m_s * h.cos();
                let boat_y = p.surge_m_s * h.cos() - p.sway_m_s * h.sin();
                let (ax, ay) = (-speed * f.sin() - boat_x, -speed * f.cos() - boat_y);
                let from = (-ax).atan2(-ay).to_degrees();
                seen.truth
                    .push((p.header.time_ns, wrap180(from - p.heading_deg)));
            }
            for r in self.vane.drain(now)? {
                seen.vane.push((r.header.time_ns, f64::from(r.angle_deg)));
            }
            Ok(())
        }
    }

    #[test]
    fn a_short_run_s_vane_readings_track_the_physics_apparent_wind_within_their_noise() {
        let bus = Bus::in_process();
        let params = Params::paper_defaults();
        let sensors = SensorsParams::shipped();
        let vane = WindVaneParams::default();
        let seen = Arc::new(Mutex::new(Seen::default()));
        let node = |n: &str| Node::new(&bus, n).expect("node");
        let (pn, an, vn, hn) = (
            node("physics"),
            node("actuators"),
            node("wind-vane"),
            node("helm"),
        );
        let helm = Helm {
            rudder: hn.publisher(RUDDER_CMD).expect("pub"),
            sail: hn.publisher(SAIL_CMD).expect("pub"),
            pose: hn.subscriber(POSE).expect("sub"),
            wind: hn.subscriber(WIND).expect("sub"),
            vane: hn.subscriber(WIND_VANE).expect("sub"),
            seen: Arc::clone(&seen),
        };
        let start = BoatState::at_rest(3.0, 4.0, 90.0);
        let dt_ns = params.env.sim.dt_ns();
        let physics = PhysicsService::new(&pn, params, 5, start).expect("physics");
        let actuators = ActuatorService::new(&an, &sensors).expect("actuators");
        let wind_vane = WindVaneService::new(&vn, vane, 11).expect("vane");
        let mut members: Vec<(Node, Box<dyn Service>)> = vec![
            (pn, Box::new(physics)),
            (an, Box::new(actuators)),
            (vn, Box::new(wind_vane)),
            (hn, Box::new(helm)),
        ];
        let seconds = 30;
        let steps = seconds * 1_000_000_000 / dt_ns;
        run_in_thread(&mut members, InThread::new(dt_ns, steps)).expect("run");
        let seen = seen.lock().expect("seen");
        // At the vane's rate.
        let rate = seen.vane.len() as f64 / seconds as f64;
        assert!(
            (rate - vane.rate_hz).abs() <= 0.2,
            "{rate} readings a second"
        );
        // The wind came from all round the boat.
        let (lo, hi) = seen
            .truth
            .iter()
            .fold((180.0f64, -180.0f64), |(lo, hi), t| {
                (lo.min(t.1), hi.max(t.1))
            });
        assert!(hi - lo > 300.0, "apparent wind from {lo} to {hi} deg only");
        // Each reading against the apparent wind of its step, past the first second. The
        // vane's lag adds to its noise while the wind swings: allow its time constant's
        // worth of the swing on top of three standard deviations.
        let mut errors = Vec::new();
        for &(t, r) in seen.vane.iter().filter(|(t, _)| *t > 1_000_000_000) {
            let at = seen
                .truth
                .iter()
                .position(|x| x.0 + dt_ns == t)
                .expect("truth");
            let earlier = seen.truth[at.saturating_sub(15)].1;
            let swing = wrap180(seen.truth[at].1 - earlier).abs();
            let e = wrap180(r - seen.truth[at].1);
            assert!(
                e.abs() <= 3.0 * vane.noise_std_deg + swing,
                "{e} deg off at {t} ns (the wind swung {swing} deg in a time constant)"
            );
            errors.push(e);
        }
        let n = errors.len() as f64;
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        assert!(n > 250.0, "{n} readings");
        // Within its noise, and noisy: the reading is the vane's, not the truth copied.
        assert!(
            rms > 0.5 * vane.noise_std_deg && rms < 2.0 * vane.noise_std_deg,
            "rms error {rms} deg against a noise of {} deg",
            vane.noise_std_deg
        );
    }
}
