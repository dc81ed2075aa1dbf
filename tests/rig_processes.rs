//! The fully emulated bench gives the same run record whether its eleven services share
//! one process, run as processes over iceoryx2, or as processes over zenoh.

mod common;

use std::time::Duration;

use common::*;

fn sail(extra: &[String]) -> String {
    let mut args = s(&[
        "sail",
        "--theta",
        "45",
        "--loops",
        "1",
        "--seeds",
        "3",
        "--json",
        "--controller",
    ]);
    args.push(
        repo_path("services/control/params/controller.toml")
            .display()
            .to_string(),
    );
    args.push("--force-map".into());
    args.push(
        repo_path("hil-rigs/maps/forward-force.csv")
            .display()
            .to_string(),
    );
    args.extend_from_slice(extra);
    let out = run(&args, Duration::from_secs(180));
    assert!(
        out.status.success(),
        "sail {extra:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8")
}

#[test]
fn run_record_is_identical_in_process_over_iceoryx2_and_over_zenoh() {
    let in_process = sail(&[]);
    let record: serde_json::Value = serde_json::from_str(in_process.trim()).expect("json");
    assert_eq!(record["finished"], true, "{record}");
    assert!(record["total_energy_j"].as_f64().expect("energy") > 0.0);

    let space = IoxSpace::new("rigproc");
    let iox = sail(&space.flags("bench"));
    assert_eq!(
        in_process, iox,
        "iceoryx2 processes differ from one process"
    );

    let mut z = s(&["--backend", "zenoh", "--rig", "bench", "--zenoh-port"]);
    z.push(free_port().to_string());
    let zen = sail(&z);
    assert_eq!(in_process, zen, "zenoh processes differ from one process");
}
