//! The current-voltage module and the electrical model behind it.

use crate::common;
use common::ns;
use sailbench_params::ShippedFile;
use sailbench_sensors::{ElectricalLoad, ElectricalParams, PowerModule, PowerReading};

const IDLE: ElectricalLoad = ElectricalLoad {
    rudder_left_rate_deg_s: 0.0,
    rudder_right_rate_deg_s: 0.0,
    sail_rate_deg_s: 0.0,
    motor_left_duty: 0.0,
    motor_right_duty: 0.0,
};

fn is_multiple(v: f64, lsb: f64) -> bool {
    let k = v / lsb;
    (k - k.round()).abs() < 1e-6
}

#[test]
fn readings_are_multiples_of_the_lsbs() {
    let mut p = ElectricalParams::shipped();
    p.ina219.shunt_noise_std_uv = 25.0;
    p.ina219.bus_noise_std_mv = 5.0;
    let mut m = PowerModule::new(&p, 4);
    let mut n = 0;
    for i in 0..=3000u64 {
        let load = ElectricalLoad {
            motor_left_duty: (i % 100) as f64 / 100.0,
            sail_rate_deg_s: (i % 37) as f64,
            ..IDLE
        };
        for r in m.step(i * 10_000_000, &load) {
            assert!(is_multiple(r.bus_voltage_v, 4e-3), "{}", r.bus_voltage_v);
            assert!(is_multiple(r.current_a * 0.1, 10e-6), "{}", r.current_a);
            assert_eq!(r.power_w, r.bus_voltage_v * r.current_a);
            n += 1;
        }
    }
    assert_eq!(n, 301);
}

#[test]
fn samples_come_at_the_sample_rate() {
    let p = ElectricalParams::shipped();
    let mut m = PowerModule::new(&p, 0);
    let mut times = Vec::new();
    // An irregular caller clock.
    let mut t = 0u64;
    for i in 0..2000u64 {
        t += 1_000_000 + (i % 13) * 700_000;
        times.extend(m.step(t, &IDLE).iter().map(|r| r.time_ns));
    }
    let period = 1e9 / p.ina219.sample_rate_hz;
    for (k, &ts) in times.iter().enumerate() {
        assert_eq!(ts, (k as f64 * period).round() as u64);
    }
    assert_eq!(times.len() as u64, t / period as u64 + 1);
    // A single long step returns every sample in it.
    let mut m = PowerModule::new(&p, 0);
    assert_eq!(m.step(ns(1.0), &IDLE).len(), 11);
}

#[test]
fn battery_voltage_falls_with_charge_and_sags_under_load() {
    let p = ElectricalParams::shipped();
    let mut m = PowerModule::new(&p, 0);
    m.step(0, &IDLE);
    let v0 = m.true_bus_voltage_v();
    let ocv0 = m.battery().ocv_v();
    let full = ElectricalLoad {
        motor_left_duty: 1.0,
        motor_right_duty: 1.0,
        ..IDLE
    };
    m.step(ns(0.01), &full);
    let v_loaded = m.true_bus_voltage_v();
    let sag = m.battery().ocv_v() - v_loaded;
    let r = p.battery.internal_resistance_ohm + p.ina219.shunt_ohm;
    println!(
        "idle {v0:.4} V, full motors {v_loaded:.4} V, sag {sag:.4} V at {:.3} A",
        m.true_current_a()
    );
    assert!((sag - r * m.true_current_a()).abs() < 1e-9);
    assert!(v_loaded < v0 - 0.1);
    // Ten minutes at idle drain the battery.
    for i in 1..=600u64 {
        m.step(ns(0.01) + ns(i as f64), &IDLE);
    }
    let drawn_mah = m.battery().drawn_mah();
    let ocv1 = m.battery().ocv_v();
    let expected =
        ocv0 - (p.battery.full_v - p.battery.empty_v) * drawn_mah / p.battery.usable_capacity_mah;
    println!("after 600 s: {drawn_mah:.2} mAh drawn, OCV {ocv1:.4} V");
    assert!(ocv1 < ocv0 - 0.02);
    assert!((ocv1 - expected).abs() < 1e-9);
}

/// Five loops of the paper (about 60 s each): electronics and servos all the
/// time, one motor at 60 % duty for 3 s per tack, five tacks per loop.
fn paper_run(m: &mut PowerModule) -> Vec<PowerReading> {
    let mut out = Vec::new();
    let dt_ns = 10_000_000u64;
    for i in 1..=30_000u64 {
        let t = i * dt_ns;
        let s_in_loop = (t / 1_000_000) % 60_000;
        let tacking = (s_in_loop % 12_000) < 3_000;
        let load = ElectricalLoad {
            rudder_left_rate_deg_s: if i % 50 < 5 { 100.0 } else { 0.0 },
            rudder_right_rate_deg_s: if i % 50 < 5 { 100.0 } else { 0.0 },
            sail_rate_deg_s: if i % 200 < 10 { 60.0 } else { 0.0 },
            motor_left_duty: if tacking { 0.6 } else { 0.0 },
            motor_right_duty: 0.0,
        };
        out.extend(m.step(t, &load));
    }
    out
}

#[test]
fn paper_length_run_stays_within_the_voltage_window() {
    let p = ElectricalParams::shipped();
    let mut m = PowerModule::new(&p, 0);
    let readings = paper_run(&mut m);
    let energy = m.load_energy_j();
    let mean_w = energy / 300.0;
    let (lo, hi) = readings.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
        (lo.min(r.bus_voltage_v), hi.max(r.bus_voltage_v))
    });
    println!(
        "5 loops: {energy:.0} J ({mean_w:.2} W mean), bus {lo:.3}..{hi:.3} V, {:.1} mAh",
        m.battery().drawn_mah()
    );
    // Order of the paper's 234-289 J per 60 s loop (the calibrated powers put about 3 W in
    // the valley).
    assert!((2.5..=6.0).contains(&mean_w), "mean power {mean_w}");
    assert!(lo >= 7.8 && hi <= 8.4, "bus {lo}..{hi}");
    // Reading energy (rectangle rule on the logged power) agrees with the truth. The 10 Hz
    // samples alias the script's 50 ms rudder pulses (they land on a pulse one time in five,
    // twice its duty): about 0.08 W of the 3.15 W mean.
    let logged: f64 = readings.iter().map(|r| r.power_w * 0.1).sum();
    assert!(
        (logged - energy).abs() / energy < 0.03,
        "logged {logged} vs {energy}"
    );
}

#[test]
fn power_reading_is_within_quantisation_of_true_power() {
    let p = ElectricalParams::shipped();
    let mut m = PowerModule::new(&p, 0);
    let bus_lsb = 4e-3;
    let i_lsb = 10e-6 / p.ina219.shunt_ohm;
    let mut worst: f64 = 0.0;
    for i in 0..=2000u64 {
        let load = ElectricalLoad {
            // Up to the tack-assist duty on both motors: inside the module's 3.2 A range.
            motor_left_duty: 0.6 * (i % 50) as f64 / 50.0,
            motor_right_duty: 0.6 * (i % 31) as f64 / 31.0,
            ..IDLE
        };
        for r in m.step(i * 100_000_000, &load) {
            let (v, a, pw) = (m.true_bus_voltage_v(), m.true_current_a(), m.true_power_w());
            assert!((r.bus_voltage_v - v).abs() <= bus_lsb / 2.0 + 1e-12);
            assert!((r.current_a - a).abs() <= i_lsb / 2.0 + 1e-12);
            let bound = v * i_lsb / 2.0 + a * bus_lsb / 2.0 + bus_lsb * i_lsb / 4.0;
            let err = (r.power_w - pw).abs();
            assert!(err <= bound + 1e-12, "power {} vs {pw}", r.power_w);
            worst = worst.max(err);
        }
    }
    println!("worst power error {worst:.5} W");
}

/// The module's energy and operating point, step by step, against the battery solved
/// before each step's draw and after it, with nothing reused: held and changing demands.
#[test]
fn the_energy_follows_the_battery_solved_before_every_draw() {
    use sailbench_sensors::{Battery, LoadModel};
    let p = ElectricalParams::shipped();
    let mut m = PowerModule::new(&p, 0);
    let loads = LoadModel::new(p.load);
    let mut battery = Battery::new(p.battery);
    let mut energy = 0.0;
    // 20 ms steps; the sample times (every 100 ms at 10 Hz) fall on step ends.
    let dt_ns = 20_000_000u64;
    for i in 1..=5000u64 {
        let load = ElectricalLoad {
            // Held for 250 steps, then changing every step for 250.
            motor_left_duty: if (i / 250) % 2 == 0 {
                0.5
            } else {
                (i % 7) as f64 / 7.0
            },
            ..IDLE
        };
        m.step(i * dt_ns, &load);
        let demand = loads.power(&load).total_w;
        let op = battery.operating(demand, p.ina219.shunt_ohm);
        battery.draw(op.current_a, dt_ns as f64 * 1e-9);
        energy += op.power_w() * (dt_ns as f64 * 1e-9);
        let after = battery.operating(demand, p.ina219.shunt_ohm);
        assert_eq!(m.load_energy_j().to_bits(), energy.to_bits(), "step {i}");
        assert_eq!(
            m.true_current_a().to_bits(),
            after.current_a.to_bits(),
            "step {i}"
        );
    }
    assert!(energy > 0.0);
}
