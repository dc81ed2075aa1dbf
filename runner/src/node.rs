//! `sailbench node`: the services of one process of a rig, built through the registry and
//! stepped as lockstep participants of the clock of another process (the runner's). The
//! command parses its flags, opens the bus and reads the run; this builds and serves.

use std::path::PathBuf;
use std::time::Duration;

use sailbench_bus::lockstep::run_group;
use sailbench_bus::{Bus, Node, Service};
use sailbench_recorder::live::LiveServer;

use sailbench_rigs::registry::{build_process, BuildOptions, ServiceKind};
use sailbench_rigs::{EmulationSetup, RunPlan, SailError};

/// How the Pi's device service of a process is made.
#[derive(Debug, Clone, Default)]
pub struct DeviceOptions {
    /// The failsafe's command timeout, ns.
    pub failsafe_timeout_ns: u64,
    /// Engage the failsafe when this process (the PC's clock) leaves the bus.
    pub link_peer: Option<String>,
    /// The real drivers on this I2C bus with this pin table (a build with `--features pi`);
    /// `None`: their emulated twins.
    pub real: Option<RealDevices>,
}

/// Where the real devices are.
#[derive(Debug, Clone)]
pub struct RealDevices {
    /// The I2C bus device, e.g. `/dev/i2c-1`.
    pub i2c: PathBuf,
    /// The pin table file.
    pub pin_table: PathBuf,
}

/// The boat's device service on `node`: real or emulated, watching its peer's link when
/// asked.
pub fn device_service(
    node: &Node,
    setup: &EmulationSetup,
    opts: &DeviceOptions,
) -> Result<Box<dyn Service>, SailError> {
    let timeout_ns = opts.failsafe_timeout_ns;
    let watch = match &opts.link_peer {
        Some(peer) => Some((node.bus().link_watch_of(&[peer])?, peer.clone())),
        None => None,
    };
    if let Some(real) = &opts.real {
        #[cfg(feature = "pi")]
        {
            let svc = sailbench_rigs::devices::real_devices(
                node,
                setup,
                timeout_ns,
                &real.i2c,
                &real.pin_table,
            )
            .map_err(|e| SailError::Setup(format!("cannot open the real devices: {e}")))?;
            return Ok(match watch {
                Some((w, p)) => Box::new(svc.watch_link(w, &p)),
                None => Box::new(svc),
            });
        }
        #[cfg(not(feature = "pi"))]
        {
            let _ = real;
            return Err(SailError::Setup(
                "--hal real: this sailbench was built without the real drivers (build with --features pi)"
                    .into(),
            ));
        }
    }
    let svc = sailbench_rigs::devices::emulated_devices(node, setup, timeout_ns)?;
    Ok(match watch {
        Some((w, p)) => Box::new(svc.watch_link(w, &p)),
        None => Box::new(svc),
    })
}

/// What a process serves besides its services' kinds.
#[derive(Debug, Default)]
pub struct NodeOptions<'a> {
    /// How the services are built (report directory, recording, failsafe).
    pub build: BuildOptions,
    /// The device service, if the process has one.
    pub devices: DeviceOptions,
    /// The live view on this server, paced to this many times real time.
    pub live: Option<(&'a LiveServer, f64)>,
    /// Longest wait for the clock.
    pub timeout: Duration,
}

/// Builds `kinds` (and the live view when asked) on `bus` for the run `setup`/`plan`, and
/// steps them as lockstep participants until the clock stops the run.
pub fn serve(
    bus: &Bus,
    kinds: &[ServiceKind],
    setup: &EmulationSetup,
    plan: &RunPlan,
    opts: &NodeOptions<'_>,
) -> Result<(), SailError> {
    setup.faults.inject_losses(bus, setup.seed)?;
    let mut members = build_process::<SailError>(bus, kinds, setup, plan, &opts.build, |node| {
        device_service(node, setup, &opts.devices)
    })?;
    if let Some((server, speed)) = opts.live {
        let node = Node::new(bus, "live")?;
        let svc = crate::pace::paced_service(server, &node, speed)?;
        members.push((node, Box::new(svc)));
    }
    run_group(&mut members, opts.timeout)?;
    Ok(())
}
