//! The layout of a rig: which services run in which process, on which machine, over which
//! transport. Made from a rig file; the run entry point ([`crate::sail_run`]) reads nothing
//! else to know where to start what.

use std::collections::BTreeMap;

use crate::registry::ServiceKind;
use crate::rig::{ClockKind, Implementation, Restart, Rig, Side, Transport};

/// One service placed in a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placed {
    /// The service.
    pub kind: ServiceKind,
    /// Real or emulated.
    pub implementation: Implementation,
}

impl Placed {
    /// Whether it is the real counterpart.
    pub fn is_real(&self) -> bool {
        self.implementation == Implementation::Real
    }
}

/// One process of a layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Process {
    /// Its name (a supervisor label; the service's name for a process of one service).
    pub name: String,
    /// The machine it runs on.
    pub side: Side,
    /// Its services, in stepping order.
    pub services: Vec<Placed>,
    /// What happens when it fails.
    pub restart: Restart,
    /// Most restarts with `on-failure`.
    pub max_restarts: u32,
}

impl Process {
    /// The names of its services, comma separated (the `sailbench node` argument).
    pub fn service_list(&self) -> String {
        self.services
            .iter()
            .map(|p| p.kind.name())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Whether it holds `kind`.
    pub fn holds(&self, kind: ServiceKind) -> bool {
        self.services.iter().any(|p| p.kind == kind)
    }
}

/// Where every service of a rig runs.
#[derive(Debug, Clone)]
pub struct Layout {
    /// The rig file it was made from.
    pub rig: Rig,
    /// The processes: one for an in-process rig.
    pub processes: Vec<Process>,
}

impl Layout {
    /// The layout a rig file describes.
    pub fn of(rig: Rig) -> Self {
        let mut processes: Vec<Process> = Vec::new();
        let mut specs: Vec<(ServiceKind, &crate::rig::ServiceSpec)> = rig
            .spec
            .services
            .iter()
            .filter_map(|(n, s)| ServiceKind::from_name(n).map(|k| (k, s)))
            .collect();
        specs.sort_by_key(|(k, _)| k.rank());
        let in_process = rig.transport() == Transport::InProcess;
        for (kind, s) in specs {
            let name = if in_process {
                "bench".to_string()
            } else {
                s.process.clone().unwrap_or_else(|| kind.name().to_string())
            };
            let placed = Placed {
                kind,
                implementation: s.implementation,
            };
            match processes.iter_mut().find(|p| p.name == name) {
                Some(p) => p.services.push(placed),
                None => processes.push(Process {
                    name,
                    side: s.side,
                    services: vec![placed],
                    restart: s.restart,
                    max_restarts: s.max_restarts,
                }),
            }
        }
        Self { rig, processes }
    }

    /// The emulated bench with its report, each service its own process on this machine over
    /// `transport` (`sailbench sail --backend`); on zenoh the runner is the router at
    /// `endpoint` (plain TCP on loopback).
    pub fn per_service(transport: Transport, endpoint: &str) -> Result<Self, crate::rig::RigError> {
        let mut kinds = crate::registry::EMULATED_BENCH.to_vec();
        kinds.push(ServiceKind::Report);
        Self::of_services(transport, endpoint, &kinds, "(--backend)")
    }

    /// The services `kinds` (with the report, which every run has) in this process: what a
    /// scenario's runs without a rig file sail on.
    pub fn in_process_of(kinds: &[ServiceKind]) -> Result<Self, crate::rig::RigError> {
        let mut kinds = kinds.to_vec();
        if !kinds.contains(&ServiceKind::Report) {
            kinds.push(ServiceKind::Report);
        }
        Self::of_services(Transport::InProcess, "", &kinds, "(the run's services)")
    }

    /// `kinds`, each its own process over `transport` (all in one for the in-process one).
    fn of_services(
        transport: Transport,
        endpoint: &str,
        kinds: &[ServiceKind],
        label: &str,
    ) -> Result<Self, crate::rig::RigError> {
        let mut text = format!(
            "name = \"per-service-{}\"\nbus_rig = \"pool\"\n",
            transport.name()
        );
        if transport == Transport::Zenoh {
            text.push_str(&format!("[zenoh]\nendpoint = {endpoint:?}\n"));
        }
        for k in kinds {
            text.push_str(&format!(
                "[services.{}]\nside = \"{}\"\ntransport = \"{}\"\n",
                k.name(),
                "pc",
                transport.name()
            ));
        }
        Ok(Self::of(Rig::parse(&text, std::path::Path::new(label))?))
    }

    /// The same placement over `transport` between its processes (a benchmark's like-for-like
    /// comparison of transports); on zenoh the runner is the router at `endpoint` (plain TCP
    /// on loopback).
    pub fn over(&self, transport: Transport, endpoint: &str) -> Result<Self, crate::rig::RigError> {
        let mut rig = self.rig.clone();
        for s in rig.spec.services.values_mut() {
            s.transport = transport;
        }
        rig.spec.zenoh = (transport == Transport::Zenoh).then(|| crate::rig::ZenohSpec {
            topology: "router".into(),
            endpoint: endpoint.to_string(),
            lease_ms: 1000,
            tls: None,
            acl: None,
        });
        rig.spec.validate(&rig.file.display().to_string())?;
        Ok(Self::of(rig))
    }

    /// Loads a shipped rig by name, or a rig file by path, and lays it out.
    pub fn resolve(name_or_path: &str) -> Result<Self, crate::rig::RigError> {
        Ok(Self::of(Rig::resolve(name_or_path)?))
    }

    /// The rig's name.
    pub fn name(&self) -> &str {
        &self.rig.spec.name
    }

    /// The transport between its processes.
    pub fn transport(&self) -> Transport {
        self.rig.transport()
    }

    /// Whether every service runs in this process.
    pub fn in_process(&self) -> bool {
        self.transport() == Transport::InProcess
    }

    /// Lockstep or real time.
    pub fn clock(&self) -> ClockKind {
        self.rig.spec.clock
    }

    /// Every placed service.
    pub fn services(&self) -> impl Iterator<Item = &Placed> {
        self.processes.iter().flat_map(|p| p.services.iter())
    }

    /// The placed service of `kind`, if the rig has it.
    pub fn service(&self, kind: ServiceKind) -> Option<&Placed> {
        self.services().find(|p| p.kind == kind)
    }

    /// The process that holds `kind`.
    pub fn process_of(&self, kind: ServiceKind) -> Option<&Process> {
        self.processes.iter().find(|p| p.holds(kind))
    }

    /// The processes of `side`.
    pub fn processes_of(&self, side: Side) -> impl Iterator<Item = &Process> {
        self.processes.iter().filter(move |p| p.side == side)
    }

    /// Per process (by name), the topics (bits by index) its bus may keep in the process
    /// ([`sailbench_bus::Bus::open_keeping_local`]): those no other process of the layout
    /// publishes and, over zenoh, subscribes to (a participant elsewhere would wait for
    /// its route, which a kept topic's publisher does not report); never the lockstep
    /// topics. Each service's topics are read off the service itself as `setup` builds
    /// it, as the access rules read them, once per service.
    pub fn kept_local(
        &self,
        setup: &crate::EmulationSetup,
    ) -> Result<BTreeMap<&str, u32>, crate::SailError> {
        let zenoh = self.transport() == Transport::Zenoh;
        let mut touched = Vec::with_capacity(self.processes.len());
        for p in &self.processes {
            let mut mask = 0u32;
            for s in &p.services {
                let (publishes, subscribes) =
                    crate::acl::service_topics_in(s.kind, s.is_real(), setup)?;
                mask |= publishes | if zenoh { subscribes } else { 0 };
            }
            touched.push(mask);
        }
        Ok(self
            .processes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let elsewhere = touched
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .fold(0, |a, (_, m)| a | m);
                (
                    p.name.as_str(),
                    !elsewhere & !sailbench_bus_schema::sys_mask(),
                )
            })
            .collect())
    }

    /// The lockstep participants (node names), over both sides.
    pub fn participants(&self) -> Vec<&'static str> {
        self.services()
            .filter(|p| p.kind.participates(p.is_real()))
            .map(|p| p.kind.name())
            .collect()
    }

    /// Whether a real device drives the boat (servos, compass, power: the device service
    /// with the real drivers).
    pub fn real_devices(&self) -> bool {
        self.service(ServiceKind::Devices)
            .is_some_and(Placed::is_real)
    }

    /// Whether the positions come from the real STAr PC.
    pub fn real_star(&self) -> bool {
        self.service(ServiceKind::Star).is_some_and(Placed::is_real)
    }

    /// What a run needs and this rig lacks: a service that makes each input of the course,
    /// the controllers and the report; None when the rig can sail a run.
    pub fn missing_for_a_run(&self) -> Option<String> {
        use ServiceKind as K;
        let has = |k: K| self.service(k).is_some();
        let mut missing: Vec<&str> = [
            K::Physics,
            K::Star,
            K::Course,
            K::Rudder,
            K::Sail,
            K::Motor,
            K::Power,
            K::Report,
        ]
        .into_iter()
        .filter(|k| !has(*k))
        .map(K::name)
        .collect();
        if !has(K::Devices) {
            missing.extend(
                [K::Actuators, K::Compass, K::PowerModule]
                    .into_iter()
                    .filter(|k| !has(*k))
                    .map(K::name),
            );
        }
        (!missing.is_empty()).then(|| missing.join(", "))
    }
}

/// The name of the PC's runner process on the bus (the clock, and the router).
pub const PC_PROCESS: &str = "rig-pc";
/// The name of the Pi's `rig up` process on the bus.
pub const PI_PROCESS: &str = "rig-pi";
/// The name under which the PC's runner offers each run's file to the Pi.
pub const RUN_OFFER: &str = "run";

/// The bus process names of the other side's processes (and the PC's runner).
pub fn layout_peers(layout: &Layout, side: Side) -> Vec<String> {
    layout
        .processes
        .iter()
        .filter(|p| p.side != side)
        .map(|p| p.service_list().replace(',', "+"))
        .chain([PC_PROCESS.to_string()])
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::SHIPPED;
    use sailbench_bus_schema::{COMPASS, ENERGY, HEARTBEAT, NAV, POSE, POWER, RUDDER_CMD, TICK};

    #[test]
    fn a_process_keeps_what_no_other_process_publishes() {
        let l = Layout::resolve("local-processes").expect("shipped rig");
        let setup = crate::EmulationSetup::generated(40.0, 1).expect("setup");
        let pc = &l.process_of(ServiceKind::Report).expect("pc process").name;
        let boat = &l
            .process_of(ServiceKind::Compass)
            .expect("boat process")
            .name;
        let bit = |t: &sailbench_bus_schema::TopicInfo| 1u32 << t.index;
        let kept = l.kept_local(&setup).expect("kept topics");
        assert_eq!(kept.len(), 2);
        // The PC's own topics, the boat's subscriptions among them.
        for t in [NAV.info(), RUDDER_CMD.info(), POSE.info(), ENERGY.info()] {
            assert!(kept[pc.as_str()] & bit(t) != 0, "pc keeps {}", t.name);
        }
        // What the boat publishes, what every node publishes, and the clock's tick.
        for t in [COMPASS.info(), POWER.info(), HEARTBEAT.info(), TICK.info()] {
            assert!(
                kept[pc.as_str()] & bit(t) == 0,
                "pc does not keep {}",
                t.name
            );
        }
        for t in [NAV.info(), RUDDER_CMD.info(), HEARTBEAT.info(), TICK.info()] {
            assert!(
                kept[boat.as_str()] & bit(t) == 0,
                "boat does not keep {}",
                t.name
            );
        }
        assert!(kept[boat.as_str()] & bit(COMPASS.info()) != 0);
    }

    #[test]
    fn every_shipped_rig_loads_and_can_sail_a_run() {
        for (name, _) in SHIPPED {
            let l = Layout::resolve(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(l.name(), *name);
            assert_eq!(l.missing_for_a_run(), None, "{name}");
            let n: usize = l.processes.iter().map(|p| p.services.len()).sum();
            assert_eq!(
                n,
                l.rig.spec.services.len(),
                "{name}: every service placed once"
            );
        }
    }

    #[test]
    fn process_groups_are_laid_out_as_the_file_says() {
        let l = Layout::resolve("local-processes").expect("shipped");
        let names: Vec<&str> = l.processes.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["pc", "boat"]);
        assert_eq!(
            l.processes[1].service_list(),
            "actuators,compass,power-module"
        );
        assert!(l.processes[0].holds(ServiceKind::Report));
        let per = Layout::resolve("local-processes-per-service").expect("shipped");
        // The eleven services the file names, and each environment sensor it carries unnamed.
        assert_eq!(
            per.processes.len(),
            11 + crate::rig::unnamed_sensors().count()
        );
        assert!(per
            .processes
            .iter()
            .all(|p| p.services.len() == 1 && p.name == p.services[0].kind.name()));
        let one = Layout::resolve("emulated").expect("shipped");
        assert_eq!(one.processes.len(), 1);
        assert!(one.in_process());
        let pi = Layout::resolve("pi-hil").expect("shipped");
        assert!(pi.real_devices() && !pi.real_star());
        assert_eq!(pi.processes_of(Side::Pi).count(), 1);
        assert!(!Layout::resolve("camera-real")
            .expect("shipped")
            .participants()
            .contains(&"star"));
    }

    #[test]
    fn unknown_rigs_and_uncovered_needs_are_named() {
        let e = Layout::resolve("moon").expect_err("unknown").to_string();
        assert!(
            e.contains("unknown rig 'moon'") && e.contains("local-processes"),
            "{e}"
        );
        let text = r#"
name = "thin"
[services.physics]
side = "pc"
transport = "in-process"
[services.report]
side = "pc"
transport = "in-process"
"#;
        let rig = Rig::parse(text, std::path::Path::new("thin.toml")).expect("valid file");
        let m = Layout::of(rig).missing_for_a_run().expect("lacks services");
        assert!(
            m.starts_with("star, course") && m.ends_with("power-module"),
            "{m}"
        );
    }

    #[test]
    fn a_process_shared_by_services_of_two_sides_is_refused() {
        let text = r#"
name = "mixed"
[zenoh]
endpoint = "tcp/127.0.0.1:7447"
[services.physics]
side = "pc"
transport = "zenoh"
process = "one"
[services.devices]
side = "pi"
transport = "zenoh"
process = "one"
"#;
        let e = Rig::parse(text, std::path::Path::new("mixed.toml"))
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("mixed.toml") && e.contains("process") && e.contains("side"),
            "{e}"
        );
    }
}
