//! How each transport under test is opened: two handles on one transport, each with
//! resources of its own test (its own iceoryx2 prefix and root path, its own loopback port).

use std::sync::atomic::{AtomicU32, Ordering};

use sailbench_bus::{BackendKind, Bus, BusConfig};

/// A transport under test.
pub trait Harness {
    /// The backend it is.
    const KIND: BackendKind;
    /// Whether it carries bytes between processes (and so decodes what it receives:
    /// fingerprints, plausibility, raw puts, liveliness).
    const CARRIES_BYTES: bool;
    /// Two handles on one transport: what the processes "pc" and "boat" of one rig would
    /// open. `tag` names the test; the resources behind the handles live as long as `Self`.
    fn open(tag: &str) -> (Self, Bus, Bus)
    where
        Self: Sized;
}

/// A rig name unique to this test process and call.
fn rig(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "{tag}{}x{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Every handle on one in-process bus (the clones share its hub).
pub struct InProcess;

impl Harness for InProcess {
    const KIND: BackendKind = BackendKind::InProcess;
    const CARRIES_BYTES: bool = false;
    fn open(_: &str) -> (Self, Bus, Bus) {
        let bus = Bus::in_process();
        (Self, bus.clone(), bus)
    }
}

/// Two iceoryx2 nodes with a prefix and root directory of the test's own.
pub struct Iceoryx2 {
    _root: tempfile::TempDir,
}

impl Harness for Iceoryx2 {
    const KIND: BackendKind = BackendKind::Iceoryx2;
    const CARRIES_BYTES: bool = false;
    fn open(tag: &str) -> (Self, Bus, Bus) {
        let root = tempfile::tempdir().expect("tempdir");
        let name = rig(tag);
        let mut c = BusConfig {
            backend: BackendKind::Iceoryx2,
            rig: name.clone(),
            ..BusConfig::default()
        };
        c.iceoryx2.prefix = format!("tc{name}_");
        c.iceoryx2.root_path = Some(root.path().to_path_buf());
        let pc = Bus::open(&c, "pc").expect("open pc");
        let boat = Bus::open(&c, "boat").expect("open boat");
        (Self { _root: root }, pc, boat)
    }
}

/// Two zenoh sessions on loopback, the boat's connecting to the pc's listener.
pub struct Zenoh;

impl Harness for Zenoh {
    const KIND: BackendKind = BackendKind::Zenoh;
    const CARRIES_BYTES: bool = true;
    fn open(tag: &str) -> (Self, Bus, Bus) {
        let name = rig(tag);
        // A port the kernel just handed out may be taken again before zenoh binds it: try
        // a few (each attempt is bounded by zenoh's own bind).
        for _ in 0..10 {
            let port = std::net::TcpListener::bind("127.0.0.1:0")
                .and_then(|l| l.local_addr())
                .expect("free port")
                .port();
            let endpoint = format!("tcp/127.0.0.1:{port}");
            let mut pc_cfg = BusConfig {
                backend: BackendKind::Zenoh,
                rig: name.clone(),
                ..BusConfig::default()
            };
            let mut boat_cfg = pc_cfg.clone();
            pc_cfg.zenoh.listen = vec![endpoint.clone()];
            boat_cfg.zenoh.connect = vec![endpoint];
            let Ok(pc) = Bus::open(&pc_cfg, "pc") else {
                continue;
            };
            let boat = Bus::open(&boat_cfg, "boat").expect("open boat");
            return (Self, pc, boat);
        }
        panic!("no loopback port for zenoh after 10 tries");
    }
}
