//! The access rules of a secured rig, derived from its layout: per identity (a certificate
//! common name of `[zenoh.acl]`) an allow-list of exactly the keys its machine's services
//! put, subscribe to, declare and ask, everything else denied; and the reading of zenoh's
//! access-control trace that reports every denial with the identity's name.
//!
//! Roles. The controller's identity (`controller_cn`) is the PC: the services the rig
//! places on the PC, the recorder (a run with `--mcap` records on the PC) and the
//! operator's tools (`echo`, `nodes`, `put`, `topics`). The boat's identities (`boat_cns`)
//! are the Pi: the services placed there and the Pi's `rig up`. What a service publishes
//! and subscribes to is read off the service itself: each is built from the registry on an
//! in-process bus and its node's topic masks are taken, so the rules follow the code.
//!
//! Keys are exact. The only wildcard in a boat's rules is the last chunk of its own
//! liveliness token and ping queryable, `_link/<process>/*` and `_ping/<process>/*`, where
//! zenoh puts the session id (random per session); the controller also reads every
//! process's link state (`_link/**`) for `sailbench nodes`. zenoh grants a message when an
//! allow rule's key expression includes the message's key, so a put on `motor/*` or
//! `sailbench/<rig>/**` is granted by no exact rule.
//!
//! Any other certificate the CA signed (say `sailbench-router`'s, which no process of the
//! rig presents to the router) matches only a catch-all subject whose one rule denies
//! everything: zenoh then traces each of its messages as denied, with its certificate name,
//! where a certificate in no subject would be dropped without a trace.

use std::collections::{BTreeMap, BTreeSet};

use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::{topics_in, STEP_DONE, TICK};

use crate::layout::Layout;
use crate::registry::{BuildOptions, ServiceKind};
use crate::rig::{AclSpec, Side};
use crate::{EmulationSetup, RunPlan, SailError, PC_PROCESS, PI_PROCESS};

/// The bus process name of `sailbench echo`.
pub const TOOL_ECHO: &str = "sailbench-echo";
/// The bus process name of `sailbench nodes`.
pub const TOOL_NODES: &str = "sailbench-nodes";
/// The bus process name of `sailbench put`.
pub const TOOL_PUT: &str = "sailbench-put";
/// The bus process name of `sailbench topics`.
pub const TOOL_TOPICS: &str = "sailbench-topics";
/// The operator's tools: processes of the controller's identity.
pub const OPERATOR_TOOLS: [&str; 4] = [TOOL_ECHO, TOOL_NODES, TOOL_PUT, TOOL_TOPICS];

/// The id of the subject every certificate matches (its only rule denies everything).
pub const ANY_CERTIFICATE: &str = "any-certificate";

/// The messages of zenoh's access control, in its config words.
pub const MESSAGES: [&str; 9] = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "liveliness_query",
    "declare_liveliness_subscriber",
];

/// Which way a message passes the router: from the identity (`ingress`) or to it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Flow {
    /// What the identity sends.
    Ingress,
    /// What the router sends to the identity.
    Egress,
}

impl Flow {
    /// zenoh's word.
    pub fn name(self) -> &'static str {
        match self {
            Self::Ingress => "ingress",
            Self::Egress => "egress",
        }
    }
}

/// What one machine's processes do on the bus.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Role {
    /// `controller` or `boat` (the subject and policy id).
    pub name: &'static str,
    /// The certificate common names of the role.
    pub cns: Vec<String>,
    /// Bus process names (their liveliness tokens and ping queryables).
    pub processes: BTreeSet<String>,
    /// Topics put.
    pub publishes: BTreeSet<&'static str>,
    /// Topics subscribed to.
    pub subscribes: BTreeSet<&'static str>,
    /// Processes whose link state it follows (liveliness tokens it subscribes to).
    pub watches: BTreeSet<String>,
    /// Offers it fetches (`_offer/<name>`).
    pub fetches: BTreeSet<&'static str>,
    /// The operator's reads: every process's link state and ping.
    pub operator: bool,
}

/// One allowed (flow, message, key).
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct Grant {
    /// Direction.
    pub flow: Flow,
    /// zenoh's message word (one of [`MESSAGES`]).
    pub message: &'static str,
    /// The key expression.
    pub key: String,
}

/// The topics `kind` (real or emulated) publishes and subscribes to, as bit masks per
/// topic index, read off the service built on an in-process bus; with the lockstep
/// participant's tick and step-done when it steps with the clock.
pub fn service_topics(kind: ServiceKind, real: bool) -> Result<(u32, u32), SailError> {
    let setup = EmulationSetup::generated(45.0, 0)
        .map_err(|e| SailError::Setup(format!("the access rules' probe setup: {e}")))?;
    service_topics_in(kind, real, &setup)
}

/// [`service_topics`] of the service as `setup` builds it (a run's own setup: no force map
/// to generate for the probe).
pub fn service_topics_in(
    kind: ServiceKind,
    real: bool,
    setup: &EmulationSetup,
) -> Result<(u32, u32), SailError> {
    let bus = Bus::in_process();
    let node = Node::new(&bus, kind.name())?;
    let dir = tempfile::tempdir()
        .map_err(|e| SailError::Setup(format!("the access rules' probe directory: {e}")))?;
    let opts = BuildOptions {
        failsafe_timeout_ns: None,
        report_dir: None,
        mcap: Some(dir.path().join("probe.mcap")),
        wall_clock_start_unix_ns: None,
    };
    if kind == ServiceKind::Devices && real {
        // The real drivers behind the same service: its topics without the emulated
        // twins' feed from the environment.
        let rig = sailbench_hal::emulated::EmulatedRig::new();
        let _dev = sailbench_devices::DeviceService::new(
            &node,
            sailbench_devices::Devices::from(rig),
            1,
            crate::devices::controller_sources(),
        )?;
    } else {
        let _svc = crate::registry::build(kind, &node, setup, &RunPlan::new(1, 1.0), &opts)?;
    }
    let (mut publishes, mut subscribes, _) = node.masks();
    if kind.participates(real) {
        publishes |= 1 << STEP_DONE.index;
        subscribes |= 1 << TICK.index;
    }
    Ok((publishes, subscribes))
}

/// The bus process name of a layout's process (`sailbench node a,b` opens the bus as
/// `a+b`).
pub fn process_name(p: &crate::layout::Process) -> String {
    p.service_list().replace(',', "+")
}

/// The roles of a secured layout: the controller (PC) and the boat (Pi).
pub fn roles(layout: &Layout, acl: &AclSpec) -> Result<Vec<Role>, SailError> {
    let mut out = Vec::new();
    for side in [Side::Pc, Side::Pi] {
        let mut role = Role {
            name: match side {
                Side::Pc => "controller",
                Side::Pi => "boat",
            },
            cns: match side {
                Side::Pc => vec![acl.controller_cn.clone()],
                Side::Pi => acl.boat_cns.clone(),
            },
            processes: BTreeSet::new(),
            publishes: BTreeSet::new(),
            subscribes: BTreeSet::new(),
            watches: BTreeSet::new(),
            fetches: BTreeSet::new(),
            operator: side == Side::Pc,
        };
        let mut services: Vec<(ServiceKind, bool)> = Vec::new();
        for p in layout.processes_of(side) {
            role.processes.insert(process_name(p));
            services.extend(p.services.iter().map(|s| (s.kind, s.is_real())));
        }
        match side {
            Side::Pc => {
                services.push((ServiceKind::Recorder, false));
                role.processes
                    .extend(OPERATOR_TOOLS.iter().map(|t| t.to_string()));
            }
            Side::Pi => {
                role.processes.insert(PI_PROCESS.to_string());
                role.watches
                    .extend(crate::layout::layout_peers(layout, Side::Pi));
                role.fetches.insert(crate::layout::RUN_OFFER);
            }
        }
        for (kind, real) in services {
            let (p, s) = service_topics(kind, real)?;
            role.publishes.extend(topics_in(p).map(|t| t.name));
            role.subscribes.extend(topics_in(s).map(|t| t.name));
        }
        out.push(role);
    }
    Ok(out)
}

/// Every process of the layout, both sides, with the runners and the operator's tools.
fn all_processes(roles: &[Role]) -> BTreeSet<String> {
    let mut all: BTreeSet<String> = roles.iter().flat_map(|r| r.processes.clone()).collect();
    all.insert(PC_PROCESS.to_string());
    all
}

/// What `role` may send and receive through the router, on the keys of bus rig `rig`.
pub fn grants(role: &Role, all: &BTreeSet<String>, rig: &str) -> Vec<Grant> {
    use sailbench_bus::link::chunk;
    let key = |rest: &str| format!("sailbench/{rig}/{rest}");
    let mut g = BTreeSet::new();
    let mut add = |flow, message, k: String| {
        g.insert(Grant {
            flow,
            message,
            key: k,
        });
    };
    for t in &role.publishes {
        add(Flow::Ingress, "put", key(t));
        // The router tells the publisher about its subscribers.
        add(Flow::Egress, "declare_subscriber", key(t));
    }
    for t in &role.subscribes {
        add(Flow::Ingress, "declare_subscriber", key(t));
        add(Flow::Egress, "put", key(t));
    }
    // Each of the role's own processes holds its liveliness token and answers pings; it
    // subscribes to the liveliness of each process it watches.
    let own = [
        (Flow::Ingress, "liveliness_token", "_link"),
        (Flow::Ingress, "declare_queryable", "_ping"),
        (Flow::Ingress, "reply", "_ping"),
        (Flow::Egress, "query", "_ping"),
    ];
    let watching = [
        (Flow::Ingress, "declare_liveliness_subscriber", "_link"),
        (Flow::Egress, "liveliness_token", "_link"),
    ];
    for (processes, rules) in [(&role.processes, &own[..]), (&role.watches, &watching[..])] {
        for p in processes {
            let p = chunk(p);
            for &(flow, message, kind) in rules {
                add(flow, message, key(&format!("{kind}/{p}/*")));
            }
        }
    }
    for o in &role.fetches {
        add(Flow::Ingress, "query", key(&format!("_offer/{}", chunk(o))));
        add(Flow::Egress, "reply", key(&format!("_offer/{}", chunk(o))));
    }
    if role.operator {
        for m in ["declare_liveliness_subscriber", "liveliness_query"] {
            add(Flow::Ingress, m, key("_link/**"));
        }
        add(Flow::Egress, "liveliness_token", key("_link/**"));
        add(Flow::Egress, "reply", key("_link/**"));
        for p in all {
            let p = chunk(p);
            add(Flow::Ingress, "query", key(&format!("_ping/{p}/*")));
            add(Flow::Egress, "reply", key(&format!("_ping/{p}/*")));
        }
    }
    g.into_iter().collect()
}

/// The access rules of a layout: the roles and their grants.
#[derive(Debug, Clone)]
pub struct AccessRules {
    /// The roles.
    pub roles: Vec<Role>,
    /// Per role name, its grants.
    pub grants: BTreeMap<&'static str, Vec<Grant>>,
}

impl AccessRules {
    /// The rules of `layout` with `acl`'s identities on bus rig `rig`.
    pub fn of(layout: &Layout, acl: &AclSpec, rig: &str) -> Result<Self, SailError> {
        let roles = roles(layout, acl)?;
        let all = all_processes(&roles);
        let grants = roles
            .iter()
            .map(|r| (r.name, grants(r, &all, rig)))
            .collect();
        Ok(Self { roles, grants })
    }

    /// The common names that some rule names.
    pub fn known_cns(&self) -> Vec<String> {
        self.roles.iter().flat_map(|r| r.cns.clone()).collect()
    }

    /// zenoh's `access_control` section: default deny; per role one allow rule per (flow,
    /// message) with its exact keys; the catch-all subject denied everything.
    pub fn json5(&self) -> String {
        let q = |v: &[String]| {
            v.iter()
                .map(|s| format!("\"{s}\""))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut rules = Vec::new();
        let mut subjects = Vec::new();
        let mut policies = Vec::new();
        for role in &self.roles {
            let mut groups: BTreeMap<(Flow, &str), Vec<String>> = BTreeMap::new();
            for g in &self.grants[role.name] {
                groups
                    .entry((g.flow, g.message))
                    .or_default()
                    .push(g.key.clone());
            }
            let mut ids = Vec::new();
            for ((flow, message), keys) in groups {
                let id = format!("{}-{}-{message}", role.name, flow.name());
                rules.push(format!(
                    "    {{ id: \"{id}\", permission: \"allow\", flows: [\"{}\"], messages: [\"{message}\"],\n      key_exprs: [{}] }}",
                    flow.name(),
                    q(&keys)
                ));
                ids.push(id);
            }
            if ids.is_empty() {
                continue;
            }
            subjects.push(format!(
                "    {{ id: \"{}\", cert_common_names: [{}] }}",
                role.name,
                q(&role.cns)
            ));
            policies.push(format!(
                "    {{ id: \"{}\", rules: [{}], subjects: [\"{}\"] }}",
                role.name,
                q(&ids),
                role.name
            ));
        }
        let all: Vec<String> = MESSAGES.iter().map(|m| m.to_string()).collect();
        rules.push(format!(
            "    {{ id: \"deny-all\", permission: \"deny\", flows: [\"ingress\", \"egress\"], messages: [{}],\n      key_exprs: [\"**\"] }}",
            q(&all)
        ));
        subjects.push(format!("    {{ id: \"{ANY_CERTIFICATE}\" }}"));
        policies.push(format!(
            "    {{ id: \"{ANY_CERTIFICATE}\", rules: [\"deny-all\"], subjects: [\"{ANY_CERTIFICATE}\"] }}"
        ));
        format!(
            "{{ enabled: true, default_permission: \"deny\",\n  rules: [\n{}\n  ],\n  subjects: [\n{}\n  ],\n  policies: [\n{}\n  ] }}",
            rules.join(",\n"),
            subjects.join(",\n"),
            policies.join(",\n")
        )
    }
}

/// What zenoh's access control refused, read from its trace (target
/// [`ACL_TRACE_TARGET`]): each denial with the identity's certificate name.
///
/// zenoh decides a message once per subject the sender matches and traces each decision
/// (`<zid> on <subject> is (un)authorized to <action> on <key>`), stopping at the first
/// allow: a message is denied when every subject denied it. With the catch-all subject a
/// certificate of the rules matches two subjects, any other certificate one, so a denial is
/// complete after that many refusals in a row on one thread. Decisions taken while zenoh
/// fills a key's permission cache are no attempts; the cache's later use is traced once
/// (`Using cached result: <zid> is unauthorized ...`).
#[derive(Debug, Default)]
pub struct DenialLog {
    known: BTreeSet<String>,
    names: BTreeMap<String, String>,
    pending: BTreeMap<u64, (String, u32)>,
    caching: BTreeMap<u64, u32>,
    denied: BTreeMap<String, (u64, bool)>,
}

/// The zenoh module whose trace events carry the access decisions.
pub const ACL_TRACE_TARGET: &str = "zenoh::net::routing::interceptor::access_control";

/// Actions zenoh evaluates when it fills a key's permission cache.
const CACHED_ACTIONS: u32 = 9;

/// The certificate common name in a zenoh subject text (`Interface(..)+CertCommonName(cn)+..`).
fn identity_of(subject: &str) -> String {
    subject
        .split('+')
        .find_map(|p| p.strip_prefix("CertCommonName(")?.strip_suffix(')'))
        .map_or_else(|| "a peer without certificate".to_string(), str::to_string)
}

impl DenialLog {
    /// A log for rules that name `known` common names.
    pub fn new(known: &[String]) -> Self {
        Self {
            known: known.iter().cloned().collect(),
            ..Self::default()
        }
    }

    /// Sets the common names the rules name.
    pub fn set_known(&mut self, known: &[String]) {
        self.known = known.iter().cloned().collect();
    }

    fn expected(&self, identity: &str) -> u32 {
        1 + u32::from(self.known.contains(identity))
    }

    fn complete(&mut self, thread: u64, denial: Option<String>) {
        self.pending.remove(&thread);
        if let Some(left) = self.caching.get_mut(&thread) {
            *left -= 1;
            if *left == 0 {
                self.caching.remove(&thread);
            }
            return;
        }
        if let Some(text) = denial {
            self.denied.entry(text).or_insert((0, false)).0 += 1;
        }
    }

    fn who(&self, zid: &str) -> String {
        self.names
            .get(zid)
            .cloned()
            .unwrap_or_else(|| "an unknown peer".into())
    }

    /// Takes one trace message of the access-control module, seen on thread `thread`.
    pub fn observe(&mut self, thread: u64, text: &str) {
        if text.contains("caching permissions for") {
            self.pending.remove(&thread);
            self.caching.insert(thread, CACHED_ACTIONS);
            return;
        }
        if let Some(rest) = text.strip_prefix("Using cached result: ") {
            if let Some((zid, what)) = rest.split_once(" is unauthorized to ") {
                let who = self.who(zid);
                let line = format!("{who} ({zid}) is unauthorized to {what}");
                self.denied.entry(line).or_insert((0, false)).0 += 1;
            }
            return;
        }
        let Some((zid, rest)) = text.split_once(" on ") else {
            return;
        };
        if zid.contains(' ') {
            return;
        }
        let (subject, what, allowed) = if let Some((s, w)) = rest.split_once(" is authorized to ") {
            (s, w, true)
        } else if let Some((s, w)) = rest.split_once(" is unauthorized to ") {
            (s, w, false)
        } else {
            return;
        };
        let identity = identity_of(subject);
        self.names.insert(zid.to_string(), identity.clone());
        let line = format!("{identity} ({zid}) is unauthorized to {what}");
        if allowed {
            self.complete(thread, None);
            return;
        }
        let count = match self.pending.get(&thread) {
            Some((l, n)) if *l == line => n + 1,
            Some((l, _)) => {
                // A decision that ended without its last refusal traced: still a denial.
                let l = l.clone();
                self.complete(thread, Some(l));
                1
            }
            None => 1,
        };
        if count >= self.expected(&identity) {
            self.complete(thread, Some(line));
        } else {
            self.pending.insert(thread, (line, count));
        }
    }

    /// Denials not reported yet, one line each (`<identity> (<zid>) is unauthorized to
    /// <action> on <key> (attempt <n>)`), marked reported.
    pub fn take_new(&mut self) -> Vec<String> {
        let mut out = Vec::new();
        for (text, (n, reported)) in self.denied.iter_mut() {
            if !*reported {
                *reported = true;
                out.push(format!("{text} (attempt {n})"));
            }
        }
        out
    }

    /// Every denial with its count.
    pub fn totals(&self) -> Vec<(String, u64)> {
        self.denied
            .iter()
            .map(|(t, (n, _))| (t.clone(), *n))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;

    fn rules(rig: &str) -> AccessRules {
        let rig = Rig::resolve(rig).expect("shipped rig");
        let acl = rig.spec.acl().cloned().expect("a secured rig");
        AccessRules::of(&Layout::of(rig), &acl, "pool").expect("rules")
    }

    fn wild(key: &str) -> bool {
        key.contains('*') || key.contains('$')
    }

    fn has(g: &[Grant], flow: Flow, message: &str, key: &str) -> bool {
        g.iter()
            .any(|x| x.flow == flow && x.message == message && x.key == key)
    }

    #[test]
    fn every_put_and_subscription_is_an_exact_key_and_nothing_may_delete() {
        for rig in ["pi-emulated", "pi-hil"] {
            let r = rules(rig);
            for (role, grants) in &r.grants {
                assert!(!grants.is_empty(), "{rig}: {role} has no grant");
                for g in grants {
                    assert_ne!(g.message, "delete", "{rig}: {role}: {g:?}");
                    if matches!(g.message, "put" | "declare_subscriber") {
                        assert!(!wild(&g.key), "{rig}: {role}: {g:?}");
                        assert!(g.key.starts_with("sailbench/pool/"), "{g:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_boat_has_no_wildcard_but_its_own_session_chunk() {
        for rig in ["pi-emulated", "pi-hil"] {
            let r = rules(rig);
            for g in &r.grants["boat"] {
                if !wild(&g.key) {
                    continue;
                }
                let rest = g
                    .key
                    .strip_prefix("sailbench/pool/")
                    .and_then(|k| k.strip_suffix("/*"))
                    .unwrap_or_else(|| panic!("{rig}: {g:?}"));
                assert!(
                    !wild(rest) && (rest.starts_with("_link/") || rest.starts_with("_ping/")),
                    "{rig}: a wildcard in {g:?}"
                );
                assert_eq!(rest.matches('/').count(), 1, "{rig}: {g:?}");
            }
        }
    }

    #[test]
    fn only_the_controller_puts_commands_and_only_the_boat_puts_device_readings() {
        let r = rules("pi-emulated");
        let (pc, pi) = (&r.grants["controller"], &r.grants["boat"]);
        for t in ["rudder/cmd", "sail/cmd", "motor/cmd"] {
            let k = format!("sailbench/pool/{t}");
            assert!(has(pc, Flow::Ingress, "put", &k), "{t}");
            assert!(!has(pi, Flow::Ingress, "put", &k), "the boat may put {t}");
            assert!(has(pi, Flow::Ingress, "declare_subscriber", &k), "{t}");
            assert!(has(pi, Flow::Egress, "put", &k), "{t}");
        }
        for t in [
            "motor/state",
            "rudder/state",
            "sail/state",
            "sensors/compass",
        ] {
            let k = format!("sailbench/pool/{t}");
            assert!(has(pi, Flow::Ingress, "put", &k), "{t}");
            assert!(
                !has(pc, Flow::Ingress, "put", &k),
                "the controller may put {t}"
            );
        }
        // The boat subscribes to what its device service reads, not to everything: no
        // wind truth, no camera fixes, no energy totals.
        for t in ["env/wind", "star/fix", "power/energy", "nav/state"] {
            let k = format!("sailbench/pool/{t}");
            assert!(!has(pi, Flow::Ingress, "declare_subscriber", &k), "{t}");
        }
        // The boat asks for the run offer and nothing else.
        let queries: Vec<&Grant> = pi
            .iter()
            .filter(|g| g.flow == Flow::Ingress && g.message == "query")
            .collect();
        assert_eq!(queries.len(), 1, "{queries:?}");
        assert_eq!(queries[0].key, "sailbench/pool/_offer/run");
        // Its tokens are its own processes' only.
        let tokens: Vec<&str> = pi
            .iter()
            .filter(|g| g.flow == Flow::Ingress && g.message == "liveliness_token")
            .map(|g| g.key.as_str())
            .collect();
        assert_eq!(
            tokens,
            [
                "sailbench/pool/_link/devices/*",
                "sailbench/pool/_link/rig-pi/*"
            ]
        );
    }

    #[test]
    fn the_real_devices_read_no_environment_truth() {
        let r = rules("pi-hil");
        let pi = &r.grants["boat"];
        assert!(!has(
            pi,
            Flow::Ingress,
            "declare_subscriber",
            "sailbench/pool/env/pose"
        ));
        let emulated = rules("pi-emulated");
        assert!(has(
            &emulated.grants["boat"],
            Flow::Ingress,
            "declare_subscriber",
            "sailbench/pool/env/pose"
        ));
    }

    #[test]
    fn the_json_names_every_identity_and_a_catch_all_that_denies() {
        let r = rules("pi-emulated");
        let j = r.json5();
        assert!(j.contains("default_permission: \"deny\""), "{j}");
        assert!(j.contains("cert_common_names: [\"sailbench-pc\"]"), "{j}");
        assert!(j.contains("cert_common_names: [\"sailbench-pi\"]"), "{j}");
        assert!(
            j.contains(&format!("{{ id: \"{ANY_CERTIFICATE}\" }}")),
            "{j}"
        );
        let allow_wild = j
            .lines()
            .filter(|l| l.contains("\"**\""))
            .collect::<Vec<_>>();
        assert_eq!(allow_wild.len(), 1, "only the deny-all rule covers **: {j}");
        assert_eq!(
            r.known_cns(),
            ["sailbench-pc".to_string(), "sailbench-pi".to_string()]
        );
    }

    fn feed(log: &mut DenialLog, thread: u64, lines: &[&str]) {
        for l in lines {
            log.observe(thread, l);
        }
    }

    const PI: &str = "Interface(eth0)+CertCommonName(sailbench-pi)+Quic+aa11";
    const ROUTER: &str = "Interface(eth0)+CertCommonName(sailbench-router)+Quic+bb22";

    #[test]
    fn a_denial_counts_once_every_subject_refused_and_not_when_one_allowed() {
        let mut log = DenialLog::new(&["sailbench-pc".into(), "sailbench-pi".into()]);
        let put = |who: &str, ok: bool, key: &str| {
            let verdict = if ok { "authorized" } else { "unauthorized" };
            let zid = who.rsplit('+').next().unwrap_or("");
            format!("{zid} on {who} is {verdict} to Put (ingress) on {key}")
        };
        // The catch-all refuses, the boat's own subject allows: no denial.
        let a = put(PI, false, "sailbench/pool/motor/state");
        let b = put(PI, true, "sailbench/pool/motor/state");
        feed(&mut log, 1, &[&a, &b]);
        assert!(log.take_new().is_empty());
        // Both of the boat's subjects refuse: one denial, named.
        let c = put(PI, false, "sailbench/pool/motor/*");
        feed(&mut log, 1, &[&c, &c]);
        let new = log.take_new();
        assert_eq!(new.len(), 1, "{new:?}");
        assert!(
            new[0].starts_with(
                "sailbench-pi (aa11) is unauthorized to Put (ingress) on sailbench/pool/motor/*"
            ),
            "{new:?}"
        );
        // A certificate in no rule has only the catch-all: each refusal is a denial.
        let d = put(ROUTER, false, "sailbench/pool/motor/cmd");
        feed(&mut log, 2, &[&d, &d, &d]);
        let totals = log.totals();
        let router = totals
            .iter()
            .find(|(t, _)| t.starts_with("sailbench-router (bb22)"))
            .expect("the router's certificate is named");
        assert_eq!(router.1, 3, "{totals:?}");
        // A cached decision names the identity learnt before.
        feed(
            &mut log,
            3,
            &["Using cached result: bb22 is unauthorized to Put (ingress) on sailbench/pool/x"],
        );
        assert!(log.take_new().iter().any(|l| l.starts_with(
            "sailbench-router (bb22) is unauthorized to Put (ingress) on sailbench/pool/x"
        )));
    }

    #[test]
    fn the_cache_computation_is_no_attempt() {
        let mut log = DenialLog::new(&["sailbench-pi".into()]);
        log.observe(
            4,
            "ACL (ingress): caching permissions for `sailbench/pool/motor/cmd` ...",
        );
        for action in [
            "Query",
            "Reply",
            "Put",
            "Delete",
            "Declare/Undeclare Subscriber",
            "Declare/Undeclare Queryable",
            "Declare/Undeclare Liveliness Token",
            "Liveliness Query",
            "Declare Liveliness Subscriber",
        ] {
            let l = format!(
                "aa11 on {PI} is unauthorized to {action} (ingress) on sailbench/pool/motor/cmd"
            );
            feed(&mut log, 4, &[&l, &l]);
        }
        assert!(log.take_new().is_empty(), "{:?}", log.totals());
        // After it, a refusal is an attempt again.
        let l =
            format!("aa11 on {PI} is unauthorized to Put (ingress) on sailbench/pool/motor/cmd");
        feed(&mut log, 4, &[&l, &l]);
        assert_eq!(log.take_new().len(), 1);
    }
}
