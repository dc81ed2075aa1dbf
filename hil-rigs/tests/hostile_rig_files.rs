//! The rig-file reader on hostile input: random text and the shipped rigs mutated (bit
//! flips, cuts, repeated spans, forged lengths, numbers replaced by 2^60, 1e308, NaN, ...).
//! Each read, and what a rig file then feeds (its layout, and a secured rig's access
//! rules), returns a named error or a value, without a panic, within a bounded time, and
//! never asks for a block much larger than its input (`tests/support/bounded.rs`).

#[path = "../../tests/support/bounded.rs"]
mod bounded;

#[global_allocator]
static ALLOC: bounded::Largest = bounded::Largest;

use std::path::Path;

use bounded::{guarded, text_mutations, Broken};
use proptest::prelude::*;
use sailbench_rigs::acl::AccessRules;
use sailbench_rigs::rig::{Rig, SHIPPED};
use sailbench_rigs::Layout;

/// Parses and checks `text` as the rig file `hostile-rig.toml`, lays it out and, when it
/// names an access list, derives the router's rules and their zenoh text. Ok(()) when
/// accepted; the error's text otherwise, which must name the file.
fn check_rig(text: String) -> Result<Result<(), String>, Broken> {
    let len = text.len();
    guarded(len, move || {
        let rig = Rig::parse(&text, Path::new("hostile-rig.toml")).map_err(|e| {
            let msg = e.to_string();
            assert!(
                msg.contains("hostile-rig.toml"),
                "the error names the file: {msg}"
            );
            msg
        })?;
        let bus_rig = rig.bus_rig().to_string();
        let acl = rig.spec.zenoh.as_ref().and_then(|z| z.acl.clone());
        let layout = Layout::of(rig);
        let _ = layout.missing_for_a_run();
        if let Some(acl) = acl {
            if let Ok(rules) = AccessRules::of(&layout, &acl, &bus_rig) {
                let _ = rules.json5();
            }
        }
        Ok(())
    })
}

#[test]
fn every_shipped_rig_passes_the_guard() {
    for (name, text) in SHIPPED {
        assert_eq!(check_rig(text.to_string()), Ok(Ok(())), "{name}");
    }
}

/// A forged lease, timeout or restart count of 2^60 and beyond: a named error naming the
/// key and the value.
#[test]
fn a_forged_count_is_a_named_error() {
    let pi = SHIPPED.iter().find(|r| r.0 == "pi-hil").expect("pi-hil").1;
    for (from, to, key) in [
        (
            "command_timeout_ms = 200",
            "command_timeout_ms = 1152921504606846976",
            "command_timeout_ms",
        ),
        (
            "lease_ms = 1000",
            "lease_ms = 1152921504606846976",
            "lease_ms",
        ),
        (
            "lease_ms = 1000",
            "lease_ms = 18446744073709551615",
            "lease_ms",
        ),
    ] {
        assert!(pi.contains(from), "{from}");
        let e = check_rig(pi.replacen(from, to, 1))
            .unwrap_or_else(|b| panic!("{to}: {b:?}"))
            .expect_err(to);
        assert!(e.contains(key), "{to}: {e}");
    }
}

proptest! {
    #![proptest_config(bounded::config(256))]

    /// Random text as a rig file.
    #[test]
    fn random_text_as_a_rig_never_breaks_the_reader(text in "\\PC{0,600}") {
        let r = check_rig(text);
        prop_assert!(r.is_ok(), "{:?}", r);
    }

    /// Each shipped rig mutated.
    #[test]
    fn a_mutated_rig_never_breaks_the_reader(
        which in any::<prop::sample::Index>(),
        m in text_mutations(),
    ) {
        let (name, text) = SHIPPED[which.index(SHIPPED.len())];
        let r = check_rig(m.apply(text));
        prop_assert!(r.is_ok(), "{}: {:?} after {:?}", name, r, m);
    }
}
