//! How each transport under test is opened: through its [`Transport`] impl, two handles on
//! one transport with resources of their own test (their own rig, iceoryx2 prefix and root
//! path, loopback port).

use std::sync::atomic::{AtomicU32, Ordering};

use sailbench_bus::transport::Transport;
use sailbench_bus::Bus;

/// A rig name unique to this test process and call.
fn rig(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "{tag}{}x{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Two handles on transport `T`: what the processes "pc" and "boat" of one rig would open
/// (on a transport of one process, two clones of one bus). `tag` names the test; the
/// resources behind the handles live as long as the directory returned.
pub fn open<T: Transport>(tag: &str) -> (tempfile::TempDir, Bus, Bus) {
    let scratch = tempfile::tempdir().expect("tempdir");
    let name = rig(tag);
    // A loopback port handed out for the pair may be taken again before the first process
    // binds it: ask for another pair a few times (each attempt is bounded by the
    // transport's own open).
    let mut last = None;
    for _ in 0..10 {
        let (first, second) = T::local_pair(&name, scratch.path());
        let pc = match Bus::open(&first, "pc") {
            Ok(pc) => pc,
            Err(e) => {
                last = Some(e);
                continue;
            }
        };
        let boat = if T::ONE_PROCESS {
            pc.clone()
        } else {
            Bus::open(&second, "boat").expect("open boat")
        };
        return (scratch, pc, boat);
    }
    panic!("{} did not open after 10 tries: {last:?}", T::NAME);
}
