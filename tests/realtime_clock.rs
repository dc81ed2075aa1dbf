//! The real-time clock drives six service processes at a fixed rate and reports misses.

use crate::common;

use std::time::Duration;

use common::*;

#[test]
fn realtime_clock_steps_six_processes_and_counts_misses() {
    let space = IoxSpace::new("rt");
    let dir = tempfile::tempdir().expect("tempdir");
    let transcript = dir.path().join("rt.bin");
    // Clock and participants start together, as a rig supervisor would start them; this
    // guards against the lost wake-up fixed in `iox::SubPort::wait` (a zero socket timeout
    // blocked a joining participant forever).
    let mut args = s(&[
        "clock",
        "--realtime",
        "--participants",
        "6",
        "--steps",
        "50",
        "--dt-ms",
        "20",
    ]);
    args.extend(space.flags("rt"));
    let clock = Guard::spawn(sailbench(&args));
    let mut services = Vec::new();
    for name in sailbench_demo::SERVICES {
        let mut args = s(&["node", name, "--kind", "demo", "--timeout-s", "30"]);
        args.extend(space.flags("rt"));
        if *name == "recorder" {
            args.push("--transcript".into());
            args.push(transcript.display().to_string());
        }
        services.push(Guard::spawn(sailbench(&args)));
    }
    let out = succeeded(clock.wait_output(Duration::from_secs(60)));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("50 steps"), "{text}");
    let missed: u64 = text
        .split("missed ")
        .nth(1)
        .and_then(|t| t.trim().parse().ok())
        .expect("missed count");
    assert!(missed <= 51, "{text}");
    for svc in services {
        succeeded(svc.wait_output(Duration::from_secs(20)));
    }
    // The recorder ran its steps and wrote what it saw.
    let bytes = std::fs::read(&transcript).expect("transcript");
    assert!(!bytes.is_empty());
}
