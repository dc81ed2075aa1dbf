//! `--live`: the Foxglove view of a run (pacing it is `sailbench_runner::pace::Pacer`).

use sailbench_recorder::live::{LiveServer, PoolScene};
use sailbench_rigs::EmulationSetup;

/// Default address of the live view.
pub const LIVE_ADDR: &str = "127.0.0.1:8765";

/// The pool of `setup` with the course's bars.
pub fn scene(setup: &EmulationSetup) -> PoolScene {
    let c = &setup.boat.controller.course;
    let p = &setup.physics.env.pool;
    PoolScene::with_bars(
        p.width_m,
        p.length_m,
        &[c.left_bar_x_m, c.middle_bar_x_m, c.right_bar_x_m],
        &[c.lower_bar_y_m, c.upper_bar_y_m],
    )
}

/// Starts the live server, telling the operator where it listens.
pub fn start(addr: &str, setup: &EmulationSetup) -> anyhow::Result<LiveServer> {
    let server = LiveServer::start(addr, scene(setup))?;
    let host = addr.rsplit_once(':').map_or(addr, |(h, _)| h);
    eprintln!(
        "live view: Foxglove WebSocket on ws://{host}:{} (open it in Foxglove: Open connection)",
        server.port()
    );
    Ok(server)
}
