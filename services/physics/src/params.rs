//! Every coefficient of the model, loaded from TOML files and validated.
//!
//! Two files: `params/boat.toml` ([`BoatParams`]) and `params/pool.toml`
//! ([`EnvParams`]: time step, fluids, pool, wind, force-map reference). The
//! shipped files are embedded, so [`Params::paper_defaults`] needs no file
//! system. Loading is `serde(deny_unknown_fields)` then [`Params::validate`].

use crate::error::ParamsError;
use crate::foil::FoilParams;
use crate::force_map::ForceMapParams;
use crate::hull::{HullParams, WindageMomentParams};
use crate::motor::MotorParams;
use crate::pool::PoolParams;
use crate::rudder::RudderParams;
use crate::sail::SailParams;
use crate::sensor::ForceSensorParams;
use crate::wind::WindParams;
use sailbench_params::{Check, ParamsFile, ShippedFile};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shipped boat file.
pub const BOAT_TOML: &str = include_str!("../params/boat.toml");
/// The shipped pool/environment file.
pub const POOL_TOML: &str = include_str!("../params/pool.toml");

/// Rigid-body and added mass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassParams {
    /// Boat mass, kg.
    pub mass_kg: f64,
    /// Added mass in surge, kg.
    pub added_mass_surge_kg: f64,
    /// Added mass in sway, kg.
    pub added_mass_sway_kg: f64,
    /// Yaw moment of inertia about the centre of gravity, kg*m^2.
    pub yaw_inertia_kg_m2: f64,
    /// Added yaw inertia, kg*m^2.
    pub added_yaw_inertia_kg_m2: f64,
}

/// Everything about the boat (`boat.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoatParams {
    /// Mass and inertia.
    pub mass: MassParams,
    /// Hull hydrodynamics and windage.
    pub hull: HullParams,
    /// Sail.
    pub sail: SailParams,
    /// Rudders.
    pub rudder: RudderParams,
    /// Bow motors.
    pub motor: MotorParams,
    /// Sail force sensor emulation.
    pub force_sensor: ForceSensorParams,
    /// The windage yaw moment (an option, off in the shipped file; a file without the
    /// table has it off).
    #[serde(default)]
    pub windage_moment: WindageMomentParams,
}

/// Fixed integration step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimParams {
    /// Time step, s.
    pub dt_s: f64,
}

impl SimParams {
    /// The step in whole nanoseconds, as the clock ticks it: the one conversion of `dt_s`
    /// that every runner and service uses, so that they count the same steps.
    pub fn dt_ns(&self) -> u64 {
        (self.dt_s * 1e9).round() as u64
    }
}

/// Fluid densities.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidParams {
    /// Air density, kg/m^3.
    pub air_density_kg_m3: f64,
    /// Water density, kg/m^3.
    pub water_density_kg_m3: f64,
}

/// The emulated pool, its wind and the simulation step (`pool.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvParams {
    /// Time step.
    pub sim: SimParams,
    /// Fluids.
    pub fluid: FluidParams,
    /// Pool geometry.
    pub pool: PoolParams,
    /// Fans' wind field.
    pub wind: WindParams,
    /// Reference condition of the forward-force map generator.
    pub force_map: ForceMapParams,
}

/// All parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// From `boat.toml`.
    pub boat: BoatParams,
    /// From `pool.toml`.
    pub env: EnvParams,
}

impl Default for Params {
    /// Same as [`Params::paper_defaults`].
    fn default() -> Self {
        Self::paper_defaults()
    }
}

impl Params {
    /// The shipped parameter files (the paper's boat, pool and wind).
    pub fn paper_defaults() -> Self {
        Self {
            boat: BoatParams::shipped(),
            env: EnvParams::shipped(),
        }
    }

    /// Parses and validates both files from text; the names appear in errors.
    pub fn from_toml_strs(
        boat_text: &str,
        boat_name: &str,
        env_text: &str,
        env_name: &str,
    ) -> Result<Self, ParamsError> {
        let boat = BoatParams::from_toml_str(boat_text, boat_name)?;
        let env = EnvParams::from_toml_str(env_text, env_name)?;
        Ok(Self { boat, env })
    }

    /// Loads and validates `boat_path` and `env_path`.
    pub fn load(boat_path: &Path, env_path: &Path) -> Result<Self, ParamsError> {
        Ok(Self {
            boat: BoatParams::load(boat_path)?,
            env: EnvParams::load(env_path)?,
        })
    }

    /// Loads `dir/boat.toml` and `dir/pool.toml`.
    pub fn load_dir(dir: &Path) -> Result<Self, ParamsError> {
        Self::load(&dir.join("boat.toml"), &dir.join("pool.toml"))
    }

    /// Validates both parts (for parameters changed in code).
    pub fn validate(&self) -> Result<(), ParamsError> {
        self.boat.validate("boat")?;
        self.env.validate("pool")
    }
}

impl ParamsFile for BoatParams {
    /// Range checks; `file` names the source in errors.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let c = Check { file };
        let m = &self.mass;
        c.open("mass.mass_kg", m.mass_kg, 0.0, 20.0)?;
        c.closed("mass.added_mass_surge_kg", m.added_mass_surge_kg, 0.0, 20.0)?;
        c.closed("mass.added_mass_sway_kg", m.added_mass_sway_kg, 0.0, 20.0)?;
        c.open("mass.yaw_inertia_kg_m2", m.yaw_inertia_kg_m2, 0.0, 10.0)?;
        c.closed(
            "mass.added_yaw_inertia_kg_m2",
            m.added_yaw_inertia_kg_m2,
            0.0,
            10.0,
        )?;
        let h = &self.hull;
        c.closed("hull.surge_linear_n_s_m", h.surge_linear_n_s_m, 0.0, 100.0)?;
        c.closed(
            "hull.surge_quadratic_n_s2_m2",
            h.surge_quadratic_n_s2_m2,
            0.0,
            100.0,
        )?;
        c.closed("hull.surge_wave_n_s4_m4", h.surge_wave_n_s4_m4, 0.0, 100.0)?;
        c.closed("hull.sway_linear_n_s_m", h.sway_linear_n_s_m, 0.0, 1000.0)?;
        c.closed(
            "hull.sway_quadratic_n_s2_m2",
            h.sway_quadratic_n_s2_m2,
            0.0,
            1000.0,
        )?;
        c.closed("hull.sway_lift_n_s2_m2", h.sway_lift_n_s2_m2, 0.0, 1000.0)?;
        c.closed("hull.lateral_centre_x_m", h.lateral_centre_x_m, -1.0, 1.0)?;
        c.closed("hull.yaw_linear_n_m_s", h.yaw_linear_n_m_s, 0.0, 10.0)?;
        c.closed("hull.yaw_lift_n_s2", h.yaw_lift_n_s2, 0.0, 10.0)?;
        c.closed(
            "hull.yaw_quadratic_n_m_s2",
            h.yaw_quadratic_n_m_s2,
            0.0,
            10.0,
        )?;
        c.closed("hull.windage_area_m2", h.windage_area_m2, 0.0, 1.0)?;
        c.closed("hull.windage_cd", h.windage_cd, 0.0, 3.0)?;
        c.open("hull.collision_radius_m", h.collision_radius_m, 0.0, 1.0)?;
        let s = &self.sail;
        c.open("sail.area_m2", s.area_m2, 0.0, 1.0)?;
        c.closed("sail.mast_x_m", s.mast_x_m, -1.0, 1.0)?;
        c.closed("sail.ce_along_boom_m", s.ce_along_boom_m, 0.0, 1.0)?;
        c.open("sail.max_angle_deg", s.max_angle_deg, 0.0, 90.0)?;
        check_foil(&c, "sail.aero", &s.aero)?;
        let soft = &s.soft;
        c.closed("sail.soft.luff_angle_deg", soft.luff_angle_deg, 0.0, 60.0)?;
        if soft.luff_angle_deg >= s.aero.stall_angle_deg {
            return Err(ParamsError::Invalid {
                file: file.to_owned(),
                key: "sail.soft.luff_angle_deg".into(),
                value: soft.luff_angle_deg.to_string(),
                expected: format!(
                    "an angle below sail.aero.stall_angle_deg ({}): the sail luffs before it stalls",
                    s.aero.stall_angle_deg
                ),
            });
        }
        c.closed("sail.soft.flog_cd", soft.flog_cd, 0.0, 3.0)?;
        c.closed("sail.soft.plateau_cl", soft.plateau_cl, 0.0, 3.0)?;
        let r = &self.rudder;
        c.open("rudder.area_m2", r.area_m2, 0.0, 0.1)?;
        c.closed("rudder.x_m", r.x_m, -1.0, 1.0)?;
        c.closed("rudder.y_m", r.y_m, 0.0, 0.5)?;
        c.open("rudder.max_angle_deg", r.max_angle_deg, 0.0, 90.0)?;
        check_foil(&c, "rudder.aero", &r.aero)?;
        let mo = &self.motor;
        c.closed("motor.max_thrust_n", mo.max_thrust_n, 0.0, 20.0)?;
        c.open(
            "motor.zero_thrust_speed_m_s",
            mo.zero_thrust_speed_m_s,
            0.0,
            10.0,
        )?;
        c.closed("motor.y_m", mo.y_m, 0.0, 0.5)?;
        let f = &self.force_sensor;
        c.closed("force_sensor.noise_std_n", f.noise_std_n, 0.0, 1.0)?;
        c.closed("force_sensor.bias_x_n", f.bias_x_n, -1.0, 1.0)?;
        c.closed("force_sensor.bias_y_n", f.bias_y_n, -1.0, 1.0)?;
        let w = &self.windage_moment;
        c.closed("windage_moment.centre_x_m", w.centre_x_m, -1.0, 1.0)?;
        c.closed("windage_moment.side_area_m2", w.side_area_m2, 0.0, 1.0)?;
        Ok(())
    }
}

impl ShippedFile for BoatParams {
    const TEXT: &'static str = BOAT_TOML;
    const NAME: &'static str = "params/boat.toml";
}

impl ParamsFile for EnvParams {
    /// Range checks; `file` names the source in errors.
    fn validate(&self, file: &str) -> Result<(), ParamsError> {
        let c = Check { file };
        c.open("sim.dt_s", self.sim.dt_s, 0.0, 0.1)?;
        let fl = &self.fluid;
        c.closed("fluid.air_density_kg_m3", fl.air_density_kg_m3, 0.5, 2.0)?;
        c.closed(
            "fluid.water_density_kg_m3",
            fl.water_density_kg_m3,
            900.0,
            1100.0,
        )?;
        c.closed("pool.width_m", self.pool.width_m, 1.0, 10_000.0)?;
        c.closed("pool.length_m", self.pool.length_m, 1.0, 10_000.0)?;
        let w = &self.wind;
        c.closed("wind.mean_speed_m_s", w.mean_speed_m_s, 0.0, 20.0)?;
        c.closed("wind.from_deg", w.from_deg, -360.0, 360.0)?;
        c.closed("wind.cross_variation", w.cross_variation, -0.5, 0.5)?;
        c.closed("wind.along_variation", w.along_variation, -0.5, 0.5)?;
        c.closed(
            "wind.gust_speed_sigma_m_s",
            w.gust_speed_sigma_m_s,
            0.0,
            5.0,
        )?;
        c.open("wind.gust_speed_tau_s", w.gust_speed_tau_s, 0.0, 1000.0)?;
        c.closed(
            "wind.gust_direction_sigma_deg",
            w.gust_direction_sigma_deg,
            0.0,
            45.0,
        )?;
        c.open(
            "wind.gust_direction_tau_s",
            w.gust_direction_tau_s,
            0.0,
            1000.0,
        )?;
        let f = &w.fan_field;
        c.closed(
            "wind.fan_field.bank_centre_x_m",
            f.bank_centre_x_m,
            0.0,
            self.pool.width_m,
        )?;
        // Zero (a file without the table) is allowed while the field is off.
        let (width, sigma) = ("wind.fan_field.bank_width_m", "wind.fan_field.mixing_sigma");
        if f.enabled {
            c.open(width, f.bank_width_m, 0.0, 100.0)?;
            c.open(sigma, f.mixing_sigma, 0.0, 100.0)?;
        } else {
            c.closed(width, f.bank_width_m, 0.0, 100.0)?;
            c.closed(sigma, f.mixing_sigma, 0.0, 100.0)?;
        }
        let m = &self.force_map;
        c.open("force_map.wind_speed_m_s", m.wind_speed_m_s, 0.0, 20.0)?;
        c.closed("force_map.boat_speed_m_s", m.boat_speed_m_s, 0.0, 5.0)?;
        c.open("force_map.theta_step_deg", m.theta_step_deg, 0.0, 90.0)?;
        c.open("force_map.phi_step_deg", m.phi_step_deg, 0.0, 90.0)?;
        Ok(())
    }
}

impl ShippedFile for EnvParams {
    const TEXT: &'static str = POOL_TOML;
    const NAME: &'static str = "params/pool.toml";
}

/// The range checks of a foil's coefficients, under `prefix`.
fn check_foil(c: &Check<'_>, prefix: &str, f: &FoilParams) -> Result<(), ParamsError> {
    let k = |name: &str| format!("{prefix}.{name}");
    c.open(&k("lift_slope_per_rad"), f.lift_slope_per_rad, 0.0, 10.0)?;
    c.open(&k("stall_angle_deg"), f.stall_angle_deg, 0.0, 60.0)?;
    c.open(&k("stall_width_deg"), f.stall_width_deg, 0.0, 30.0)?;
    c.closed(&k("cd0"), f.cd0, 0.0, 1.0)?;
    c.closed(&k("induced_drag_factor"), f.induced_drag_factor, 0.0, 2.0)?;
    c.closed(&k("cd90"), f.cd90, 0.0, 3.0)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_step_in_nanoseconds_is_the_nearest_whole_one() {
        for (dt_s, ns) in [
            (0.02, 20_000_000),
            (0.001, 1_000_000),
            (1.0 / 3.0, 333_333_333),
        ] {
            assert_eq!(SimParams { dt_s }.dt_ns(), ns, "{dt_s}");
        }
        assert_eq!(Params::paper_defaults().env.sim.dt_ns(), 20_000_000);
    }

    #[test]
    fn defaults_are_valid() {
        Params::paper_defaults().validate().unwrap();
    }
}
