//! Bus flags shared by every subcommand: a TOML file first, then flags override it.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use sailbench_bus::{BackendKind, BusConfig, ZenohMode};

/// Which bus to join.
#[derive(Args, Debug, Clone, Default)]
pub struct BusArgs {
    /// Bus config file (TOML: backend, rig, [iceoryx2], [zenoh]); flags override it.
    #[arg(long, value_name = "FILE")]
    pub bus_config: Option<PathBuf>,
    /// Backend: in-process, iceoryx2 or zenoh.
    #[arg(long)]
    pub backend: Option<String>,
    /// Rig name (the `<rig>` of `sailbench/<rig>/<topic>`).
    #[arg(long)]
    pub rig: Option<String>,
    /// iceoryx2 file prefix (isolates bench instances on one machine).
    #[arg(long)]
    pub iox_prefix: Option<String>,
    /// iceoryx2 root directory.
    #[arg(long, value_name = "DIR")]
    pub iox_root: Option<PathBuf>,
    /// zenoh mode: peer, client or router.
    #[arg(long)]
    pub zenoh_mode: Option<String>,
    /// zenoh endpoint to listen on (repeatable), e.g. tcp/127.0.0.1:7447.
    #[arg(long)]
    pub listen: Vec<String>,
    /// zenoh endpoint to connect to (repeatable).
    #[arg(long)]
    pub connect: Vec<String>,
    /// zenoh JSON5 config file (TLS, access control) applied before the flags.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
}

impl BusArgs {
    /// The bus config: file, then flags.
    pub fn config(&self) -> anyhow::Result<BusConfig> {
        let mut cfg = match &self.bus_config {
            Some(path) => {
                let text = sailbench_params::read_text(path)
                    .with_context(|| format!("cannot read bus config {}", path.display()))?;
                toml::from_str::<BusConfig>(&text)
                    .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?
            }
            None => BusConfig::default(),
        };
        if let Some(b) = &self.backend {
            cfg.backend = b.parse::<BackendKind>()?;
        }
        if let Some(r) = &self.rig {
            cfg.rig = r.clone();
        }
        if let Some(p) = &self.iox_prefix {
            cfg.iceoryx2.prefix = p.clone();
        }
        if let Some(r) = &self.iox_root {
            cfg.iceoryx2.root_path = Some(r.clone());
        }
        if let Some(m) = &self.zenoh_mode {
            cfg.zenoh.mode = match m.as_str() {
                "peer" => ZenohMode::Peer,
                "client" => ZenohMode::Client,
                "router" => ZenohMode::Router,
                other => anyhow::bail!("--zenoh-mode {other:?}: expected peer, client or router"),
            };
        }
        if !self.listen.is_empty() {
            cfg.zenoh.listen = self.listen.clone();
        }
        if !self.connect.is_empty() {
            cfg.zenoh.connect = self.connect.clone();
        }
        if let Some(z) = &self.zenoh_config {
            cfg.zenoh.config_file = Some(z.clone());
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// The topic of this name, or an error that lists the topics there are.
pub fn named_topic(name: &str) -> anyhow::Result<&'static sailbench_bus_schema::TopicInfo> {
    sailbench_bus_schema::topic_by_name(name).ok_or_else(|| {
        let all: Vec<&str> = sailbench_bus_schema::TOPICS
            .iter()
            .map(|t| t.name)
            .collect();
        anyhow::anyhow!("unknown topic '{name}': expected one of {}", all.join(", "))
    })
}
