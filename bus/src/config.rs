//! Which backend a process uses and how it is set up; chosen at start-up, never compiled in.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::BusError;

/// The three backends service code can run over.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BackendKind {
    /// One process, plain queues, deterministic, no shared memory.
    #[default]
    InProcess,
    /// Separate processes on one machine, zero-copy shared memory.
    Iceoryx2,
    /// Across machines, postcard payloads on `sailbench/<rig>/<topic>`.
    Zenoh,
}

// Its names (`BackendKind::name`, `FromStr`) come from the transports' own
// (`crate::transport`).

/// iceoryx2 settings. Tests give each run its own prefix and root path.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IceoryxSettings {
    /// Prefix of every iceoryx2 file of this bench instance.
    pub prefix: String,
    /// Directory for iceoryx2's files (`None`: iceoryx2's default).
    pub root_path: Option<PathBuf>,
}

impl Default for IceoryxSettings {
    fn default() -> Self {
        Self {
            prefix: "sailbench_".into(),
            root_path: None,
        }
    }
}

/// zenoh session mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ZenohMode {
    /// Peer to peer.
    #[default]
    Peer,
    /// Client of a router (`zenohd` or a sailbench process in router mode).
    Client,
    /// Router: other sessions connect to it.
    Router,
}

impl ZenohMode {
    fn name(self) -> &'static str {
        match self {
            Self::Peer => "peer",
            Self::Client => "client",
            Self::Router => "router",
        }
    }
}

/// zenoh settings. By default nothing listens beyond loopback and multicast scouting is off.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohSettings {
    /// Session mode.
    pub mode: ZenohMode,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// UDP multicast scouting (off by default: it would leave the loopback interface).
    pub multicast_scouting: bool,
    /// A zenoh JSON5 config file applied first (TLS, access control, ...); the keys above
    /// override it.
    pub config_file: Option<PathBuf>,
}

impl Default for ZenohSettings {
    fn default() -> Self {
        Self {
            mode: ZenohMode::Peer,
            listen: Vec::new(),
            connect: Vec::new(),
            multicast_scouting: false,
            config_file: None,
        }
    }
}

impl ZenohSettings {
    /// The zenoh config these settings describe.
    pub fn to_zenoh_config(&self) -> Result<zenoh::Config, BusError> {
        let mut cfg = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| BusError::Config {
                key: "zenoh.config_file".into(),
                value: path.display().to_string(),
                expected: format!("a readable zenoh JSON5 config ({e})"),
            })?,
            None => zenoh::Config::default(),
        };
        let set = |cfg: &mut zenoh::Config, key: &str, json: String| {
            cfg.insert_json5(key, &json).map_err(|e| BusError::Config {
                key: format!("zenoh.{key}"),
                value: json.clone(),
                expected: format!("a value zenoh accepts ({e})"),
            })
        };
        set(&mut cfg, "mode", format!("\"{}\"", self.mode.name()))?;
        set(
            &mut cfg,
            "scouting/multicast/enabled",
            self.multicast_scouting.to_string(),
        )?;
        for ep in self.listen.iter().chain(&self.connect) {
            check_endpoint(ep)?;
        }
        // An empty listen list would make a peer or router listen on every interface.
        let listen = if self.listen.is_empty() && self.mode != ZenohMode::Client {
            vec!["tcp/127.0.0.1:0".to_string()]
        } else {
            self.listen.clone()
        };
        set(&mut cfg, "listen/endpoints", json_list(&listen))?;
        set(&mut cfg, "connect/endpoints", json_list(&self.connect))?;
        // Keep the timestamping and the admin space out of the hot path.
        set(&mut cfg, "timestamping/enabled", "false".into())?;
        // A router sleeps its scouting delay (500 ms by default) before `open` returns, to
        // find peers by scouting; one that scouts nothing and connects to no one has none
        // to find (its clients come to it), so it starts at once unless a config file says
        // otherwise. That was a quarter of a one-run zenoh campaign's wall time.
        let delay_unset = cfg
            .get_json("scouting/delay")
            .is_ok_and(|v| v.trim() == "null");
        if self.mode == ZenohMode::Router
            && self.connect.is_empty()
            && !self.multicast_scouting
            && delay_unset
        {
            set(&mut cfg, "scouting/delay", "0".into())?;
        }
        Ok(cfg)
    }
}

fn json_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|s| format!("\"{s}\"")).collect();
    format!("[{}]", quoted.join(","))
}

fn check_endpoint(ep: &str) -> Result<(), BusError> {
    let ok = ep
        .split_once('/')
        .is_some_and(|(proto, addr)| !proto.is_empty() && !addr.is_empty())
        && !ep.contains('"');
    if ok {
        Ok(())
    } else {
        Err(BusError::Config {
            key: "zenoh.listen/connect".into(),
            value: ep.into(),
            expected: "an endpoint like tcp/127.0.0.1:7447".into(),
        })
    }
}

/// Everything a process needs to join the bus.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BusConfig {
    /// Backend.
    pub backend: BackendKind,
    /// Rig name: the second part of every zenoh key and iceoryx2 service name.
    pub rig: String,
    /// iceoryx2 settings.
    pub iceoryx2: IceoryxSettings,
    /// zenoh settings.
    pub zenoh: ZenohSettings,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            backend: BackendKind::InProcess,
            rig: "default".into(),
            iceoryx2: IceoryxSettings::default(),
            zenoh: ZenohSettings::default(),
        }
    }
}

impl BusConfig {
    /// The defaults of `backend` for the rig `rig`.
    pub fn of(backend: BackendKind, rig: &str) -> Self {
        Self {
            backend,
            rig: rig.into(),
            ..Self::default()
        }
    }

    /// Checks the values serde cannot.
    pub fn validate(&self) -> Result<(), BusError> {
        if !is_plain_name(&self.rig, &['-', '_']) {
            return Err(BusError::Config {
                key: "rig".into(),
                value: self.rig.clone(),
                expected: "a non-empty name of letters, digits, '-' and '_'".into(),
            });
        }
        let prefix = &self.iceoryx2.prefix;
        if prefix.len() > 32 || !is_plain_name(prefix, &['_', '-', '.']) {
            return Err(BusError::Config {
                key: "iceoryx2.prefix".into(),
                value: prefix.clone(),
                expected: "1-32 characters of letters, digits, '_', '-', '.'".into(),
            });
        }
        Ok(())
    }

    /// The zenoh key of a topic: `sailbench/<rig>/<topic>`.
    pub fn zenoh_key(&self, topic: &str) -> String {
        format!("sailbench/{}/{}", self.rig, topic)
    }
}

/// `s` is not empty and is made only of ASCII letters, digits and the characters of `also`:
/// the rule for the names that become part of keys and file names (a rig's, an iceoryx2
/// prefix).
pub fn is_plain_name(s: &str, also: &[char]) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || also.contains(&c))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn delay(z: &ZenohSettings) -> String {
        let cfg = z.to_zenoh_config().expect("config");
        cfg.get_json("scouting/delay").expect("key")
    }

    #[test]
    fn only_a_router_with_no_one_to_find_skips_the_scouting_delay() {
        let router = ZenohSettings {
            mode: ZenohMode::Router,
            listen: vec!["tcp/127.0.0.1:7447".into()],
            ..ZenohSettings::default()
        };
        assert_eq!(delay(&router), "0");
        // A peer, a router that connects to another, a scouting router: zenoh's default.
        let peer = ZenohSettings::default();
        let linked = ZenohSettings {
            connect: vec!["tcp/127.0.0.1:7448".into()],
            ..router.clone()
        };
        let scouting = ZenohSettings {
            multicast_scouting: true,
            ..router.clone()
        };
        for z in [&peer, &linked, &scouting] {
            assert_eq!(delay(z), "null", "{z:?}");
        }
        // A config file's delay stands.
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("z.json5");
        std::fs::write(&file, "{ scouting: { delay: 250 } }").expect("write");
        let from_file = ZenohSettings {
            config_file: Some(file),
            ..router
        };
        assert_eq!(delay(&from_file), "250");
    }
}
