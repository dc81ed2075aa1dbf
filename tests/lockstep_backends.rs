//! The same scripted six-service exchange under the lockstep clock gives byte-identical
//! transcripts in one process, as six iceoryx2 processes and as six zenoh processes.

use crate::common;

use std::time::Duration;

use common::*;

/// The report and transcript of the 1500-step demo of `seed`, then `extra`.
fn demo(
    seed: &str,
    extra: &[String],
    transcript: &std::path::Path,
) -> (serde_json::Value, Vec<u8>) {
    let mut args = s(&["demo", "--json", "--steps", "1500", "--seed", seed]);
    args.push("--transcript".into());
    args.push(transcript.display().to_string());
    args.extend_from_slice(extra);
    let out = run_ok(&args, Duration::from_secs(120));
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("demo --json prints JSON");
    (report, std::fs::read(transcript).expect("transcript"))
}

#[test]
fn lockstep_exchange_is_byte_identical_on_all_three_backends() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (r_in, t_in) = demo("7", &[], &dir.path().join("in.bin"));
    let space = IoxSpace::new("lockstep");
    let (r_iox, t_iox) = demo("7", &space.flags("ls"), &dir.path().join("iox.bin"));
    let mut zflags = s(&["--backend", "zenoh", "--rig", "ls", "--zenoh-port"]);
    zflags.push(free_port().to_string());
    let (r_z, t_z) = demo("7", &zflags, &dir.path().join("z.bin"));

    assert_eq!(r_in["backend"], "in-process");
    assert_eq!(r_iox["backend"], "iceoryx2");
    assert_eq!(r_z["backend"], "zenoh");
    // Every step of 1500 records messages: the transcript is far from empty.
    assert!(t_in.len() > 100_000, "{}", t_in.len());
    assert!(t_in == t_iox, "iceoryx2 transcript differs from in-process");
    assert!(t_in == t_z, "zenoh transcript differs from in-process");
    assert_eq!(r_in["transcript_digest"], r_z["transcript_digest"]);
}

#[test]
fn another_seed_gives_another_transcript() {
    // Guards the test above against a transcript that ignores its inputs.
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, a) = demo("7", &[], &dir.path().join("a.bin"));
    let (_, b) = demo("8", &[], &dir.path().join("b.bin"));
    assert_eq!(a.len(), b.len());
    assert!(a != b);
}
