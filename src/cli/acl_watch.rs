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
