use serde::Serialize;

/// One completed loop.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LoopRecord {
    /// Loop index, from 0.
    pub index: u32,
    /// Time the loop took, s.
    pub time_s: f64,
    /// Energy of the loop, J, integrated from the power module's samples.
    pub energy_j: f64,
    /// Tacks started in the loop.
    pub tacks: u32,
}

/// What a run of the course produced.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RunRecord {
    /// Close-hauled heading angle theta, degrees.
    pub theta_deg: f64,
    /// Seed of the environment's noise.
    pub seed: u64,
    /// Completed loops.
    pub loops: Vec<LoopRecord>,
    /// Energy of the completed loops, J.
    pub total_energy_j: f64,
    /// Energy spent in tacks (tack start to tack end), averaged per tack, J.
    pub tacking_energy_per_tack_j: f64,
    /// Tacks completed.
    pub tacks_completed: u32,
    /// Times the boat touched a wall.
    pub left_pool: u32,
    /// Sim time run, s.
    pub sim_s: f64,
    /// True when every requested loop was completed within the time limit.
    pub finished: bool,
}
