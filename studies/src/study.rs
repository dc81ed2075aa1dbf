//! The one error of the studies that sail a scenario's runs and read its files: the
//! optimiser, the polar, the sensitivity sweep and the campaign benchmark.

/// Why a study could not finish.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// A scenario file.
    #[error(transparent)]
    Scenario(#[from] sailbench_scenarios::ScenarioError),
    /// A campaign directory or a campaign that could not run.
    #[error(transparent)]
    Campaign(#[from] sailbench_scenarios::campaign::CampaignError),
    /// A parameter file or a measured table.
    #[error(transparent)]
    Params(#[from] sailbench_params::ParamsError),
    /// A figure or a file of the result.
    #[error(transparent)]
    Report(#[from] crate::report::ReportError),
    /// A layout could not be made.
    #[error(transparent)]
    Rig(#[from] sailbench_rigs::rig::RigError),
    /// A temporary directory or a port could not be had.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A run failed.
    #[error("{what}: {reason}")]
    Run {
        /// Which run or figure.
        what: String,
        /// Why.
        reason: String,
    },
    /// A bad request, or the study could not go on (the search, a table without energies).
    #[error("{0}")]
    Input(String),
}
