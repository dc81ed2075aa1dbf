//! Rig files: which service runs where (the PC or the Pi), real or emulated, over which
//! transport, and how the zenoh link between the machines is secured.
//!
//! TOML, `deny_unknown_fields`, then [`RigFile::validate`]; every error names the file, the
//! key (dotted path), the value and what was expected. The shipped rigs are in
//! `hil-rigs/rigs/`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::registry::ServiceKind;

/// The rigs shipped in `hil-rigs/rigs/`, built into the program so that a rig name works
/// from any directory.
pub const SHIPPED: &[(&str, &str)] = &[
    ("emulated", include_str!("../rigs/emulated.toml")),
    ("hal-emulated", include_str!("../rigs/hal-emulated.toml")),
    (
        "local-processes",
        include_str!("../rigs/local-processes.toml"),
    ),
    (
        "local-processes-per-service",
        include_str!("../rigs/local-processes-per-service.toml"),
    ),
    ("pi-emulated", include_str!("../rigs/pi-emulated.toml")),
    ("pi-hil", include_str!("../rigs/pi-hil.toml")),
    ("camera-real", include_str!("../rigs/camera-real.toml")),
];

/// The names of the shipped rigs, comma separated.
pub fn shipped_names() -> String {
    SHIPPED.iter().map(|r| r.0).collect::<Vec<_>>().join(", ")
}

/// Why a rig file was refused.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The file could not be read.
    #[error("{file}: cannot read the rig file: {source}")]
    Read {
        /// The file.
        file: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Not TOML, a wrong type or an unknown key.
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// toml's message (names the key and the line).
        message: String,
    },
    /// No shipped rig has this name.
    #[error("unknown rig '{name}': expected {expected}")]
    Unknown {
        /// The name.
        name: String,
        /// What there is.
        expected: String,
    },
    /// A certificate file of `[zenoh.tls]` cannot serve (names the file).
    #[error(transparent)]
    Certificate(#[from] crate::certs::CertError),
    /// A value serde accepted but the rig cannot run with.
    #[error("{file}: key `{key}` = {value}: expected {expected}")]
    Invalid {
        /// The file.
        file: String,
        /// Dotted key.
        key: String,
        /// The value found.
        value: String,
        /// What was expected.
        expected: String,
    },
}

/// A machine of the rig.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "kebab-case")]
pub enum Side {
    /// The bench PC: environment, controllers, recorder, the clock.
    Pc,
    /// The boat's Raspberry Pi.
    Pi,
}

impl Side {
    /// Name as in the file.
    pub fn name(self) -> &'static str {
        match self {
            Self::Pc => "pc",
            Self::Pi => "pi",
        }
    }
}

impl std::str::FromStr for Side {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pc" => Ok(Self::Pc),
            "pi" => Ok(Self::Pi),
            other => Err(format!("side {other:?}: expected pc or pi")),
        }
    }
}

/// Real hardware or its emulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Implementation {
    /// Emulated on the bench.
    #[default]
    Emulated,
    /// Real: `devices` drives the real drivers, `star` takes the real STAr PC's positions.
    Real,
}

/// How a service reaches the others: the bus backend (one word for one concept: a rig
/// file says `in-process`, `iceoryx2` or `zenoh`, as `--backend` does).
pub use sailbench_bus::BackendKind as Transport;

pub use sailbench_supervisor::Restart;

/// How the clock steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ClockKind {
    /// Tick / step-done barrier: bit-identical runs.
    #[default]
    Lockstep,
    /// Fixed wall-clock rate, deadline misses counted: what real hardware needs.
    Realtime,
}

/// One service of the rig.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServiceSpec {
    /// Which machine runs it.
    pub side: Side,
    /// Real or emulated.
    #[serde(default, rename = "impl")]
    pub implementation: Implementation,
    /// Transport.
    pub transport: Transport,
    /// Restart policy.
    #[serde(default)]
    pub restart: Restart,
    /// Most restarts with `on-failure`.
    #[serde(default = "default_max_restarts")]
    pub max_restarts: u32,
    /// The process it runs in (absent: a process of its own, named after it). Services
    /// that name the same process run in it together, stepped in the bench's order.
    #[serde(default)]
    pub process: Option<String>,
}

fn default_max_restarts() -> u32 {
    3
}

/// The boat side's failsafe.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailsafeSpec {
    /// Safe state after this long without a command, ms.
    #[serde(default = "default_timeout_ms")]
    pub command_timeout_ms: u64,
}

fn default_timeout_ms() -> u64 {
    200
}

impl Default for FailsafeSpec {
    fn default() -> Self {
        Self {
            command_timeout_ms: default_timeout_ms(),
        }
    }
}

/// Real hardware of the Pi.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HardwareSpec {
    /// The pin table (which PCA9685 channel drives what).
    pub pin_table: PathBuf,
    /// The I2C bus.
    #[serde(default = "default_i2c")]
    pub i2c_bus: PathBuf,
}

fn default_i2c() -> PathBuf {
    PathBuf::from("/dev/i2c-1")
}

/// The real STAr PC.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StarSpec {
    /// UDP address `sailbench star-link` binds.
    pub bind: String,
}

/// zenoh between the machines.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohSpec {
    /// `router`: the PC's `rig up` is the router and every service a client of it;
    /// `peer`: peer to peer, the Pi connects to the PC.
    #[serde(default = "default_topology")]
    pub topology: String,
    /// Where the PC listens for the other machine: `quic/<addr>:<port>` or `tls/...` (both
    /// TLS 1.3 with the `[zenoh.tls]` certificates), or plain `tcp/...`.
    /// Loopback by default: nothing leaves the machine until the lab's address is set.
    #[serde(default = "default_endpoint")]
    pub endpoint: String,
    /// Lease of a link, ms: a lost link is noticed within about this long.
    #[serde(default = "default_lease")]
    pub lease_ms: u64,
    /// TLS.
    #[serde(default)]
    pub tls: Option<TlsSpec>,
    /// Access control on the router.
    #[serde(default)]
    pub acl: Option<AclSpec>,
}

fn default_topology() -> String {
    "router".into()
}
fn default_endpoint() -> String {
    "quic/127.0.0.1:7447".into()
}
fn default_lease() -> u64 {
    1000
}

/// TLS files (made by `sailbench certs --out <dir>`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsSpec {
    /// Directory with ca.pem and <name>.pem / <name>-key.pem for pc, pi and router.
    pub certs_dir: PathBuf,
    /// Require client certificates (mutual TLS).
    #[serde(default = "yes")]
    pub mutual: bool,
}

fn yes() -> bool {
    true
}

/// Who may do what.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AclSpec {
    /// Certificate common name of the PC's controller: the only identity allowed to put
    /// actuator commands.
    #[serde(default = "default_controller")]
    pub controller_cn: String,
    /// Certificate common names allowed on the rig otherwise (the Pi).
    #[serde(default = "default_others")]
    pub boat_cns: Vec<String>,
}

impl AclSpec {
    /// Every common name the rules name: the controller's, then the boat's.
    pub fn common_names(&self) -> Vec<String> {
        std::iter::once(self.controller_cn.clone())
            .chain(self.boat_cns.iter().cloned())
            .collect()
    }
}

fn default_controller() -> String {
    "sailbench-pc".into()
}
fn default_others() -> Vec<String> {
    vec!["sailbench-pi".into()]
}

/// A rig file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigFile {
    /// Rig name (also the `<rig>` of the zenoh keys unless `bus_rig` is set).
    pub name: String,
    /// What the rig is for.
    #[serde(default)]
    pub description: String,
    /// The `<rig>` of `sailbench/<rig>/<topic>`.
    #[serde(default)]
    pub bus_rig: Option<String>,
    /// Lockstep or real time.
    #[serde(default)]
    pub clock: ClockKind,
    /// The boat side's failsafe.
    #[serde(default)]
    pub failsafe: FailsafeSpec,
    /// Real hardware of the Pi (needed when `devices` is real).
    #[serde(default)]
    pub hardware: Option<HardwareSpec>,
    /// The real STAr PC (needed when `star` is real).
    #[serde(default)]
    pub star_link: Option<StarSpec>,
    /// zenoh between the machines (needed when a service uses zenoh).
    #[serde(default)]
    pub zenoh: Option<ZenohSpec>,
    /// The services by name. The environment's sensors a rig carries without naming them
    /// ([`unnamed_sensors`]) are added beside the physics when the file is read.
    pub services: BTreeMap<String, ServiceSpec>,
    /// Environment sensors of [`unnamed_sensors`] this rig leaves out.
    #[serde(default)]
    pub without: Vec<String>,
}

/// The environment's sensors every rig with the physics carries without naming them: those
/// with no other counterpart (`sailbench_env::EmulatedSensor::in_every_rig`). A file may
/// place one itself (`[services.<name>]`) or leave it out (`without = ["<name>"]`).
pub fn unnamed_sensors() -> impl Iterator<Item = &'static str> {
    sailbench_env::SENSORS
        .iter()
        .filter(|s| s.in_every_rig())
        .map(|s| s.name)
}

/// A loaded, checked rig.
#[derive(Debug, Clone)]
pub struct Rig {
    /// The file it came from.
    pub file: PathBuf,
    /// Its content.
    pub spec: RigFile,
    /// The text it was parsed from (what a campaign's fingerprint covers).
    pub text: String,
}

impl Rig {
    /// A shipped rig by name (see [`SHIPPED`]), or a rig file by path (a value with a `/`
    /// or ending in `.toml`).
    pub fn resolve(name_or_path: &str) -> Result<Self, RigError> {
        let p = Path::new(name_or_path);
        if name_or_path.contains('/') || p.extension().is_some() {
            return Self::load(p);
        }
        match SHIPPED.iter().find(|r| r.0 == name_or_path) {
            Some((name, text)) => Self::parse(
                text,
                &Path::new("hil-rigs/rigs").join(format!("{name}.toml")),
            ),
            None => Err(RigError::Unknown {
                name: name_or_path.to_string(),
                expected: format!(
                    "a shipped rig ({}) or the path of a rig file",
                    shipped_names()
                ),
            }),
        }
    }

    /// Reads and checks `path`.
    pub fn load(path: &Path) -> Result<Self, RigError> {
        let file = path.display().to_string();
        let text = sailbench_params::read_text(path).map_err(|source| RigError::Read {
            file: file.clone(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks `text` as if read from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Self, RigError> {
        let file = path.display().to_string();
        let mut spec: RigFile = toml::from_str(text).map_err(|e| RigError::Parse {
            file: file.clone(),
            message: e.to_string(),
        })?;
        spec.place_beside_physics(unnamed_sensors());
        spec.validate(&file)?;
        Ok(Self {
            file: path.to_path_buf(),
            spec,
            text: text.to_string(),
        })
    }

    /// The files the rig names must be there (relative paths: from the working directory);
    /// `certs` checks that certificate directory instead of the rig's: the CA, and the
    /// certificates and keys `side` presents (the PC's router and processes, or the Pi's),
    /// or without a side those that are there (at least the PC's or the Pi's).
    pub fn check_files(&self, certs: Option<&Path>, side: Option<Side>) -> Result<(), RigError> {
        let file = self.file.display().to_string();
        if let Some(h) = &self.spec.hardware {
            if !h.pin_table.is_file() {
                return Err(RigError::Invalid {
                    file,
                    key: "hardware.pin_table".into(),
                    value: format!("{:?}", h.pin_table.display().to_string()),
                    expected: "an existing pin table file".into(),
                });
            }
        }
        if let Some(tls) = self.spec.zenoh.as_ref().and_then(|z| z.tls.as_ref()) {
            let dir = certs.unwrap_or(&tls.certs_dir);
            if !dir.join("ca.pem").is_file() {
                return Err(RigError::Invalid {
                    file,
                    key: "zenoh.tls.certs_dir".into(),
                    value: format!("{:?}", dir.display().to_string()),
                    expected: format!(
                        "a directory with ca.pem (make one with `sailbench certs --out {}`)",
                        dir.display()
                    ),
                });
            }
            let z = self.spec.zenoh.as_ref();
            let acl = self.spec.acl();
            let id = |name: &str, cns: Vec<String>| crate::certs::Identity {
                name: name.to_string(),
                common_names: cns,
            };
            let pc = id(
                "pc",
                acl.map(|a| vec![a.controller_cn.clone()])
                    .unwrap_or_default(),
            );
            let pi = id("pi", acl.map(|a| a.boat_cns.clone()).unwrap_or_default());
            let router = id("router", Vec::new());
            let routed = z.is_some_and(|z| z.topology == "router");
            let (required, optional) = match side {
                Some(Side::Pc) if routed => (vec![router, pc], vec![]),
                Some(Side::Pc) => (vec![pc], vec![]),
                Some(Side::Pi) => (vec![pi], vec![]),
                None => (vec![], vec![pc, pi, router]),
            };
            crate::certs::check_dir(dir, &required, &optional)?;
        }
        Ok(())
    }

    /// The bus rig name.
    pub fn bus_rig(&self) -> &str {
        self.spec.bus_rig.as_deref().unwrap_or(&self.spec.name)
    }

    /// The rig's single transport.
    pub fn transport(&self) -> Transport {
        self.spec
            .services
            .values()
            .next()
            .map_or(Transport::InProcess, |s| s.transport)
    }

    /// Services of `side`, in name order.
    pub fn services_of(&self, side: Side) -> Vec<(&str, &ServiceSpec)> {
        self.spec
            .services
            .iter()
            .filter(|(_, s)| s.side == side)
            .map(|(n, s)| (n.as_str(), s))
            .collect()
    }

    /// Whether a service is a lockstep participant (the real STAr link is not: it
    /// publishes as datagrams arrive).
    pub fn participates(name: &str, s: &ServiceSpec) -> bool {
        ServiceKind::from_name(name)
            .is_some_and(|k| k.participates(s.implementation == Implementation::Real))
    }

    /// Whether the service `name` is on the rig with its real implementation.
    pub fn is_real(&self, name: &str) -> bool {
        self.spec
            .services
            .get(name)
            .is_some_and(|s| s.implementation == Implementation::Real)
    }
}

impl RigFile {
    /// The access rules of `[zenoh.acl]`, if the rig has them.
    pub fn acl(&self) -> Option<&AclSpec> {
        self.zenoh.as_ref().and_then(|z| z.acl.as_ref())
    }

    /// Places each of `sensors` that the file neither names nor leaves out (`without`) as
    /// the physics is placed: its side, transport, process and restart policy, emulated. A
    /// rig without the physics gets none of them (they read what the physics publishes).
    fn place_beside_physics(&mut self, sensors: impl IntoIterator<Item = &'static str>) {
        let Some(physics) = self.services.get(ServiceKind::Physics.name()).cloned() else {
            return;
        };
        for name in sensors {
            if !self.services.contains_key(name) && !self.without.iter().any(|w| w == name) {
                let spec = ServiceSpec {
                    implementation: Implementation::Emulated,
                    ..physics.clone()
                };
                self.services.insert(name.to_string(), spec);
            }
        }
    }

    /// The checks serde cannot make.
    pub fn validate(&self, file: &str) -> Result<(), RigError> {
        let bad = |key: &str, value: &dyn std::fmt::Display, expected: &str| RigError::Invalid {
            file: file.to_string(),
            key: key.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        };
        let name_ok =
            |n: &str| n.len() <= 32 && sailbench_bus::config::is_plain_name(n, &['-', '_']);
        if !name_ok(&self.name) {
            return Err(bad(
                "name",
                &format!("{:?}", self.name),
                "1-32 letters, digits, '-' or '_'",
            ));
        }
        if let Some(b) = &self.bus_rig {
            if !name_ok(b) {
                return Err(bad(
                    "bus_rig",
                    &format!("{b:?}"),
                    "1-32 letters, digits, '-' or '_'",
                ));
            }
        }
        if self.services.is_empty() {
            return Err(bad("services", &"{}", "at least one service"));
        }
        let t = self.failsafe.command_timeout_ms;
        if !(10..=10_000).contains(&t) {
            return Err(bad("failsafe.command_timeout_ms", &t, "10 to 10000 ms"));
        }
        for (i, w) in self.without.iter().enumerate() {
            let unnamed: Vec<&str> = unnamed_sensors().collect();
            if !unnamed.contains(&w.as_str()) || self.services.contains_key(w) {
                return Err(bad(
                    &format!("without[{i}]"),
                    &format!("{w:?}"),
                    &format!(
                        "an environment sensor the rig does not place itself, of: {}",
                        if unnamed.is_empty() {
                            "(none)".to_string()
                        } else {
                            unnamed.join(", ")
                        }
                    ),
                ));
            }
        }
        let first = self.services.values().next().map(|s| s.transport);
        for (name, s) in &self.services {
            let key = |k: &str| format!("services.{name}.{k}");
            let Some(kind) = ServiceKind::from_name(name) else {
                return Err(bad(
                    &format!("services.{name}"),
                    &format!("{name:?}"),
                    &format!("a service of {}", ServiceKind::names()),
                ));
            };
            if let Some(p) = &s.process {
                if !name_ok(p) {
                    return Err(bad(
                        &key("process"),
                        &format!("{p:?}"),
                        "1-32 letters, digits, '-' or '_'",
                    ));
                }
                if s.transport == Transport::InProcess {
                    return Err(bad(
                        &key("process"),
                        &format!("{p:?}"),
                        "no process name on an in-process rig (every service is in one process)",
                    ));
                }
                if kind == ServiceKind::Star && s.implementation == Implementation::Real {
                    return Err(bad(
                        &key("process"),
                        &format!("{p:?}"),
                        "no shared process for the real STAr link (it is `sailbench star-link`, a process of its own)",
                    ));
                }
                let mates: Vec<(&String, &ServiceSpec)> = self
                    .services
                    .iter()
                    .filter(|(_, o)| o.process.as_deref() == Some(p.as_str()))
                    .collect();
                if let Some((other, o)) = mates.iter().find(|(_, o)| {
                    o.side != s.side || o.restart != s.restart || o.max_restarts != s.max_restarts
                }) {
                    return Err(bad(
                        &key("process"),
                        &format!("{p:?}"),
                        &format!(
                            "the side, restart and max_restarts of every service in that process (`{other}` has side {}, restart {:?})",
                            o.side.name(),
                            o.restart
                        ),
                    ));
                }
                if self.services.contains_key(p)
                    && self.services[p].process.as_deref() != Some(p.as_str())
                {
                    return Err(bad(
                        &key("process"),
                        &format!("{p:?}"),
                        &format!("a process name that is not the name of another service's own process (`{p}`)"),
                    ));
                }
            }
            if Some(s.transport) != first {
                return Err(bad(
                    &key("transport"),
                    &format!("{:?}", s.transport.name()),
                    &format!(
                        "the transport of every other service ({:?}); mixing transports needs the bridge, which rig up does not start",
                        first.map_or("", Transport::name)
                    ),
                ));
            }
            if s.side == Side::Pi && s.transport != Transport::Zenoh {
                return Err(bad(
                    &key("transport"),
                    &format!("{:?}", s.transport.name()),
                    "\"zenoh\" for a service on the Pi (the only transport between machines)",
                ));
            }
            if s.implementation == Implementation::Real && !kind.has_real() {
                return Err(bad(
                    &key("impl"),
                    &"\"real\"",
                    "\"emulated\" (only devices and star have a real counterpart)",
                ));
            }
            if s.implementation == Implementation::Real && s.transport == Transport::InProcess {
                return Err(bad(
                    &key("transport"),
                    &"\"in-process\"",
                    "iceoryx2 or zenoh for a real service (it runs as its own process)",
                ));
            }
            if s.restart == Restart::OnFailure && !(1..=100).contains(&s.max_restarts) {
                return Err(bad(&key("max_restarts"), &s.max_restarts, "1 to 100"));
            }
        }
        if self.services.contains_key("devices") {
            if let Some(e) = self
                .services
                .keys()
                .find(|n| ServiceKind::from_name(n).is_some_and(|k| k.replaced_by_devices()))
            {
                return Err(bad(
                    &format!("services.{e}"),
                    &format!("{e:?}"),
                    "no emulator of a device the `devices` service already drives",
                ));
            }
        }
        let real = |n: &str| {
            self.services
                .get(n)
                .is_some_and(|s| s.implementation == Implementation::Real)
        };
        if (real("devices") || real("star")) && self.clock != ClockKind::Realtime {
            return Err(bad(
                "clock",
                &"\"lockstep\"",
                "\"realtime\" on a rig with real hardware (it cannot wait for the clock)",
            ));
        }
        if real("devices") && self.hardware.is_none() {
            return Err(bad(
                "hardware",
                &"(missing)",
                "a [hardware] table with pin_table when devices is real",
            ));
        }
        if real("star") && self.star_link.is_none() {
            return Err(bad(
                "star_link",
                &"(missing)",
                "a [star_link] table with bind when star is real",
            ));
        }
        if let Some(sl) = &self.star_link {
            if sl.bind.parse::<std::net::SocketAddr>().is_err() {
                return Err(bad(
                    "star_link.bind",
                    &format!("{:?}", sl.bind),
                    "an address:port like 127.0.0.1:5005",
                ));
            }
        }
        let zenoh = first == Some(Transport::Zenoh);
        match (&self.zenoh, zenoh) {
            (None, true) => {
                return Err(bad(
                    "zenoh",
                    &"(missing)",
                    "a [zenoh] table when services use zenoh",
                ))
            }
            (Some(z), _) => validate_zenoh(z, &bad)?,
            _ => {}
        }
        if let Some(z) = &self.zenoh {
            // zenoh 1.10's TLS link reads and writes one rustls stream from two tasks at
            // once (upstream eclipse-zenoh/zenoh#2557); under the traffic of a lockstep run
            // a message stays undelivered and the clock waits for it forever. Its QUIC link
            // carries the same mutual TLS without that fault.
            if zenoh && self.clock == ClockKind::Lockstep && z.endpoint.starts_with("tls/") {
                return Err(bad(
                    "zenoh.endpoint",
                    &format!("{:?}", z.endpoint),
                    "quic/<ip>:<port> (or tcp/) with clock = \"lockstep\": lockstep over \
                     zenoh's tls/ link stalls",
                ));
            }
        }
        Ok(())
    }
}

fn validate_zenoh(
    z: &ZenohSpec,
    bad: &dyn Fn(&str, &dyn std::fmt::Display, &str) -> RigError,
) -> Result<(), RigError> {
    if !matches!(z.topology.as_str(), "router" | "peer") {
        return Err(bad(
            "zenoh.topology",
            &format!("{:?}", z.topology),
            "\"router\" or \"peer\"",
        ));
    }
    let (proto, addr) = z.endpoint.split_once('/').unwrap_or(("", ""));
    if !matches!(proto, "tcp" | "tls" | "quic") || addr.parse::<std::net::SocketAddr>().is_err() {
        return Err(bad(
            "zenoh.endpoint",
            &format!("{:?}", z.endpoint),
            "quic/<ip>:<port>, tls/<ip>:<port> or tcp/<ip>:<port>",
        ));
    }
    if z.tls.is_some() != (proto != "tcp") {
        return Err(bad(
            "zenoh.endpoint",
            &format!("{:?}", z.endpoint),
            "a quic/ or tls/ endpoint exactly when [zenoh.tls] is set",
        ));
    }
    if !(100..=60_000).contains(&z.lease_ms) {
        return Err(bad("zenoh.lease_ms", &z.lease_ms, "100 to 60000 ms"));
    }
    if let Some(acl) = &z.acl {
        if z.tls.as_ref().is_none_or(|t| !t.mutual) {
            return Err(bad(
                "zenoh.acl",
                &"(set)",
                "[zenoh.tls] with mutual = true: the access rules name certificate common names",
            ));
        }
        if z.topology != "router" {
            return Err(bad(
                "zenoh.topology",
                &format!("{:?}", z.topology),
                "\"router\" with [zenoh.acl]: the router is where the rules are enforced",
            ));
        }
        let cn_ok = |c: &str| !c.is_empty() && !c.contains('"');
        if !cn_ok(&acl.controller_cn) {
            return Err(bad(
                "zenoh.acl.controller_cn",
                &format!("{:?}", acl.controller_cn),
                "a certificate common name",
            ));
        }
        if let Some((i, c)) = acl
            .boat_cns
            .iter()
            .enumerate()
            .find(|(_, c)| !cn_ok(c) || **c == acl.controller_cn)
        {
            return Err(bad(
                &format!("zenoh.acl.boat_cns[{i}]"),
                &format!("{c:?}"),
                "a certificate common name other than the controller's",
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sailbench_params::testing::assert_mentions;

    const GOOD: &str = r#"
name = "t"
[zenoh]
endpoint = "quic/127.0.0.1:7447"
[zenoh.tls]
certs_dir = "certs"
[zenoh.acl]
[services.physics]
side = "pc"
transport = "zenoh"
[services.devices]
side = "pi"
transport = "zenoh"
restart = "on-failure"
"#;

    fn err(text: &str) -> String {
        Rig::parse(text, Path::new("rig.toml"))
            .expect_err("must be refused")
            .to_string()
    }

    #[test]
    fn the_good_rig_loads_with_defaults() {
        let r = Rig::parse(GOOD, Path::new("rig.toml")).expect("valid");
        assert_eq!(r.spec.failsafe.command_timeout_ms, 200);
        assert_eq!(r.spec.services["devices"].max_restarts, 3);
        assert_eq!(r.bus_rig(), "t");
        assert_eq!(r.services_of(Side::Pi).len(), 1);
    }

    #[test]
    fn errors_name_file_key_value_and_expectation() {
        let e = err(&GOOD.replace("side = \"pi\"", "side = \"moon\""));
        assert_mentions(&e, &["rig.toml", "moon"]);
        let e = err(&format!("{GOOD}\nextra = 1\n"));
        assert_mentions(&e, &["unknown field", "extra"]);
        let e = err(&GOOD.replace("[services.physics]", "[services.warp]"));
        assert_mentions(&e, &["services.warp", "expected a service of"]);
        let e = err(&GOOD.replace("[zenoh.acl]", "[failsafe]\ncommand_timeout_ms = 5"));
        assert!(
            e.contains("`failsafe.command_timeout_ms` = 5: expected 10 to 10000 ms"),
            "{e}"
        );
        let e = err(&GOOD.replacen(
            "side = \"pi\"\ntransport = \"zenoh\"",
            "side = \"pi\"\ntransport = \"iceoryx2\"",
            1,
        ));
        assert!(e.contains("services.devices.transport"), "{e}");
        let e = err(&GOOD.replace("quic/127.0.0.1:7447", "quic/lab-pc:7447"));
        assert!(e.contains("`zenoh.endpoint` = \"quic/lab-pc:7447\""), "{e}");
        let e = err(&GOOD.replace("[zenoh.tls]\ncerts_dir = \"certs\"", ""));
        assert!(e.contains("zenoh.endpoint"), "{e}");
        let e = err(&GOOD.replace(
            "transport = \"zenoh\"\nrestart",
            "impl = \"real\"\ntransport = \"zenoh\"\nrestart",
        ));
        assert_mentions(&e, &["`clock`", "realtime"]);
        let e = err(&format!(
            "{GOOD}\n[services.actuators]\nside = \"pc\"\ntransport = \"zenoh\"\n"
        ));
        assert!(e.contains("services.actuators"), "{e}");
        let e = err(&GOOD.replace(
            "restart = \"on-failure\"",
            "restart = \"on-failure\"\nmax_restarts = 0",
        ));
        assert!(e.contains("services.devices.max_restarts` = 0"), "{e}");
    }

    #[test]
    fn lockstep_over_the_tls_link_is_refused_real_time_over_it_is_not() {
        let tls = GOOD.replace("quic/", "tls/");
        let e = err(&tls);
        assert_mentions(
            &e,
            &["`zenoh.endpoint` = \"tls/127.0.0.1:7447\"", "lockstep"],
        );
        let realtime = tls.replace("name = \"t\"", "name = \"t\"\nclock = \"realtime\"");
        Rig::parse(&realtime, Path::new("rig.toml")).expect("real time over tls/ is allowed");
        let tcp = GOOD
            .replace("quic/", "tcp/")
            .replace("[zenoh.tls]\ncerts_dir = \"certs\"\n[zenoh.acl]\n", "");
        Rig::parse(&tcp, Path::new("rig.toml")).expect("lockstep over tcp/ is allowed");
    }

    #[test]
    fn an_unnamed_sensor_is_placed_as_the_physics_is_unless_left_out() {
        let text = "name = \"u\"\n[services.physics]\nside = \"pc\"\ntransport = \"iceoryx2\"\n\
                    process = \"pc\"\nrestart = \"on-failure\"\nmax_restarts = 2\n\
                    [services.report]\nside = \"pc\"\ntransport = \"iceoryx2\"\nprocess = \"pc\"\n\
                    restart = \"on-failure\"\nmax_restarts = 2\n";
        let mut spec: RigFile = toml::from_str(text).expect("toml");
        // The mechanism, with the compass standing for a sensor no rig names.
        spec.place_beside_physics(["compass"]);
        let c = &spec.services["compass"];
        let p = &spec.services["physics"];
        assert_eq!(c.process.as_deref(), Some("pc"));
        assert_eq!((c.side, c.transport), (p.side, p.transport));
        assert_eq!((c.restart, c.max_restarts), (Restart::OnFailure, 2));
        assert_eq!(c.implementation, Implementation::Emulated);
        spec.validate("u.toml").expect("a valid rig");
        // Left out, or on a rig without the physics, it is not placed.
        let mut out: RigFile =
            toml::from_str(&format!("without = [\"compass\"]\n{text}")).expect("toml");
        out.place_beside_physics(["compass"]);
        assert!(!out.services.contains_key("compass"));
        let mut thin: RigFile = toml::from_str(
            "name = \"t\"\n[services.report]\nside = \"pc\"\ntransport = \"in-process\"\n",
        )
        .expect("toml");
        thin.place_beside_physics(["compass"]);
        assert_eq!(thin.services.len(), 1);
        // What the file reads: every sensor of the table without a counterpart is there.
        let r = Rig::parse(text, Path::new("u.toml")).expect("valid");
        for name in unnamed_sensors() {
            assert_eq!(
                r.spec.services[name].process.as_deref(),
                Some("pc"),
                "{name}"
            );
        }
        // `without` names only such a sensor.
        let e = err(&format!("without = [\"compass\"]\n{text}"));
        assert!(e.contains("u.toml") || e.contains("rig.toml"), "{e}");
        assert_mentions(
            &e,
            &[
                "`without[0]` = \"compass\"",
                "expected an environment sensor",
            ],
        );
    }
}
