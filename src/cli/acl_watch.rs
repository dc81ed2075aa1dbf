//! Reports what zenoh's access control refused. zenoh drops a denied message silently at
//! the enforcing side and only traces it, so the router process listens to those trace
//! events (target `zenoh::net::routing::interceptor::access_control`) with a tracing layer
//! of its own, counts them per (peer, action, key) and prints each new one.

use std::collections::BTreeMap;
use std::sync::Mutex;

use tracing::field::{Field, Visit};
use tracing::{Event, Subscriber};
use tracing_subscriber::layer::{Context, Layer};

/// The module of zenoh whose trace events say what was denied.
pub const ACL_TARGET: &str = "zenoh::net::routing::interceptor::access_control";

/// Denied attempts: text -> (count, printed).
static DENIED: Mutex<BTreeMap<String, (u64, bool)>> = Mutex::new(BTreeMap::new());

/// Who a zenoh id is (its interface, certificate common name, ...), learnt from the
/// decisions zenoh traces with the subject spelled out.
static SUBJECTS: Mutex<BTreeMap<String, String>> = Mutex::new(BTreeMap::new());

fn learn_subject(text: &str) {
    // "<zid> on <subject> is (un)authorized to ..."
    if let Some((zid, rest)) = text.split_once(" on ") {
        if let Some((subject, _)) = rest.split_once(" is ") {
            if !zid.contains(' ') {
                SUBJECTS
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .insert(zid.to_string(), subject.to_string());
            }
        }
    }
}

thread_local! {
    /// Inside zenoh's computation of a key's permission cache: its decisions are no
    /// attempts (it evaluates every action once when a key is first declared).
    static CACHING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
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

impl<S: Subscriber> Layer<S> for AclWatch {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let mut m = Message(String::new());
        event.record(&mut m);
        if m.0.contains("caching permissions for") {
            CACHING.with(|c| c.set(true));
            return;
        }
        learn_subject(&m.0);
        if CACHING.with(|c| c.get()) {
            // The last action the cache computation evaluates.
            if m.0.contains("Declare Liveliness Subscriber (") {
                CACHING.with(|c| c.set(false));
            }
            return;
        }
        let text = m.0.trim_start_matches("Using cached result: ");
        if !text.contains(" is unauthorized to ") {
            return;
        }
        let mut text = text.to_string();
        if let Some((zid, rest)) = text.split_once(" is unauthorized to ") {
            if !zid.contains(" on ") {
                let who = SUBJECTS
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .get(zid)
                    .cloned();
                if let Some(who) = who {
                    text = format!("{zid} on {who} is unauthorized to {rest}");
                }
            }
        }
        let mut d = DENIED.lock().unwrap_or_else(|p| p.into_inner());
        d.entry(text).or_insert((0, false)).0 += 1;
    }
}

/// Prints denials not printed yet.
pub fn report_new() {
    let mut d = DENIED.lock().unwrap_or_else(|p| p.into_inner());
    for (text, (n, printed)) in d.iter_mut() {
        if !*printed {
            *printed = true;
            println!("rig: access denied: {text} (attempt {n})");
        }
    }
}

/// Prints the totals.
pub fn summary() {
    let d = DENIED.lock().unwrap_or_else(|p| p.into_inner());
    let total: u64 = d.values().map(|(n, _)| n).sum();
    if total > 0 {
        println!("rig: access control denied {total} messages");
        for (text, (n, _)) in d.iter() {
            println!("rig:   {n} x {text}");
        }
    }
}
