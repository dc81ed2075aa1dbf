//! `bench links` on loopback: the secured QUIC link carries the lockstep pattern (bursts
//! both ways, each step waiting for the other's) to the end, as plain TCP does, and every
//! round trip comes back.

use crate::common;

use std::time::Duration;

use common::*;

#[test]
fn quic_with_mutual_tls_carries_the_lockstep_pattern_like_tcp() {
    let port = free_port().to_string();
    let out = run_ok(
        &s(&[
            "bench", "links", "--json", "--links", "tcp,quic", "--rounds", "200", "--steps", "400",
            "--port", &port,
        ]),
        Duration::from_secs(120),
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let links = v["links"].as_array().expect("links");
    assert_eq!(links.len(), 2, "{v}");
    for l in links {
        assert_eq!(l["lockstep_steps_done"], 400, "{l}");
        assert!(l["stalled_at_step"].is_null(), "{l}");
        assert_eq!(l["lost_rounds"], 0, "{l}");
        assert!(l["rtt_p50_us"].as_f64().expect("rtt") > 0.0, "{l}");
    }
    assert_eq!(links[1]["link"], "quic");
    assert!(links[1]["lockstep_vs_baseline"].as_f64().expect("ratio") > 0.0);
}

#[test]
fn an_unknown_link_is_named() {
    run_refused(
        &s(&["bench", "links", "--links", "tcp,carrier-pigeon"]),
        Duration::from_secs(30),
        &["carrier-pigeon", "expected tcp, tls or quic"],
    );
}
