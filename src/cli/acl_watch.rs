//! Reports what zenoh's access control refused. zenoh drops a denied message silently at
//! the enforcing side and only traces it, so the router process listens to those trace
//! events with a tracing layer of its own and hands them to the rigs' denial log
//! ([`sailbench_rigs::acl::DenialLog`]), which names the identity of every denial; this
//! module only prints.

use std::hash::{Hash, Hasher};
use std::sync::Mutex;

use sailbench_rigs::acl::DenialLog;
use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// The module of zenoh whose trace events say what was denied.
pub const ACL_TARGET: &str = sailbench_rigs::acl::ACL_TRACE_TARGET;

static LOG: Mutex<Option<DenialLog>> = Mutex::new(None);

fn with_log<T>(f: impl FnOnce(&mut DenialLog) -> T) -> T {
    let mut g = LOG.lock().unwrap_or_else(|p| p.into_inner());
    f(g.get_or_insert_with(DenialLog::default))
}

/// The common names the router's rules name (each of them matches two subjects).
pub fn set_known(cns: &[String]) {
    with_log(|l| l.set_known(cns));
}

/// The layer that collects denials.
#[derive(Debug, Default)]
pub struct AclWatch;

struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

fn thread_key() -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    std::thread::current().id().hash(&mut h);
    h.finish()
}

impl<S: Subscriber> Layer<S> for AclWatch {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let mut m = Message(String::new());
        event.record(&mut m);
        with_log(|l| l.observe(thread_key(), &m.0));
    }
}

/// Prints denials not printed yet.
pub fn report_new() {
    for line in with_log(DenialLog::take_new) {
        println!("rig: access denied: {line}");
    }
}

/// Prints the totals.
pub fn summary() {
    let totals = with_log(|l| l.totals());
    let total: u64 = totals.iter().map(|(_, n)| n).sum();
    if total > 0 {
        println!("rig: access control denied {total} messages");
        for (text, n) in totals {
            println!("rig:   {n} x {text}");
        }
    }
}

/// How often [`Watch`] prints the denials seen meanwhile.
const WATCH_EVERY: std::time::Duration = std::time::Duration::from_millis(250);

/// Prints the router's denials while a command that is not `rig up` (a campaign, an
/// optimisation) runs a secured rig, with the same printer (`report_new`, then `summary`
/// when it drops). A rig without an access list has nothing to watch.
#[derive(Debug)]
pub struct Watch {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// A [`Watch`] for `rig` when it names an access list.
pub fn watch(rig: &sailbench_rigs::rig::Rig) -> Option<Watch> {
    let acl = rig.spec.zenoh.as_ref()?.acl.as_ref()?;
    set_known(&acl.common_names());
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flag = std::sync::Arc::clone(&stop);
    let thread = std::thread::Builder::new()
        .name("acl-watch".into())
        .spawn(move || {
            while !flag.load(std::sync::atomic::Ordering::SeqCst) {
                std::thread::sleep(WATCH_EVERY);
                report_new();
            }
        })
        .ok()?;
    Some(Watch {
        stop,
        thread: Some(thread),
    })
}

impl Drop for Watch {
    fn drop(&mut self) {
        self.stop.store(true, std::sync::atomic::Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        report_new();
        summary();
    }
}
