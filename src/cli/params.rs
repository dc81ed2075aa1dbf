//! `sailbench params`: every value of the shipped parameter files with its unit, source and
//! plausible range (`doc`: docs/parameters.md), or a check of given files.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand};
use sailbench_params::provenance;

/// `sailbench params`.
#[derive(Args, Debug)]
pub struct ParamsArgs {
    #[command(subcommand)]
    pub cmd: ParamsCmd,
}

/// What to do.
#[derive(Subcommand, Debug)]
pub enum ParamsCmd {
    /// Print docs/parameters.md from the shipped files (fails when a value has no source or
    /// lies outside its plausible range).
    Doc,
    /// Check parameter files (default: the shipped ones): every value annotated, each inside
    /// its plausible range unless marked tuned.
    Check {
        /// Files to check.
        files: Vec<PathBuf>,
    },
}

/// The shipped parameter files, as built into the binary, with their paths in the repository.
pub fn shipped() -> [(&'static str, &'static str); 6] {
    use sailbench_control::config::CONTROLLER_TOML;
    use sailbench_physics::params::{BOAT_TOML, POOL_TOML};
    use sailbench_sensors::electrical_params::ELECTRICAL_TOML;
    use sailbench_sensors::{sensors_params::SENSORS_TOML, star_params::STAR_TOML};
    [
        ("services/physics/params/boat.toml", BOAT_TOML),
        ("services/physics/params/pool.toml", POOL_TOML),
        ("services/control/params/controller.toml", CONTROLLER_TOML),
        ("services/sensors/params/electrical.toml", ELECTRICAL_TOML),
        ("services/sensors/params/sensors.toml", SENSORS_TOML),
        ("services/sensors/params/star.toml", STAR_TOML),
    ]
}

/// `sailbench params ...`.
pub fn params(a: ParamsArgs) -> anyhow::Result<()> {
    match a.cmd {
        ParamsCmd::Doc => print!("{}", provenance::markdown(&shipped())?),
        ParamsCmd::Check { files } => {
            let given: Vec<(String, String)> = if files.is_empty() {
                shipped()
                    .iter()
                    .map(|(name, text)| (name.to_string(), text.to_string()))
                    .collect()
            } else {
                files
                    .iter()
                    .map(|f| Ok((f.display().to_string(), sailbench_params::read(f)?)))
                    .collect::<anyhow::Result<_>>()?
            };
            for (name, text) in &given {
                let n = provenance::check(text, name)
                    .with_context(|| name.clone())?
                    .len();
                println!("{name}: {n} values, each with unit, source and a plausible value");
            }
        }
    }
    Ok(())
}
