//! The `camera-real` rig: real STAr positions in, every other service emulated. The test
//! plays the STAr PC: it watches the boat (the physics' true pose, as the ceiling cameras
//! see it) and sends the STAr datagrams over UDP to the rig's `star-link`. The course
//! controller has no other position source, so the boat only gets round its bars if those
//! datagrams reach it.

use crate::common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use common::*;
use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::{CAMERA_FIX, NAV, POSE};

/// Sim (= rig) seconds the rig runs in real time.
const RUN_S: f64 = 40.0;

#[test]
fn camera_real_sails_the_course_on_positions_from_a_star_pc() {
    let space = IoxSpace::new("camreal");
    let rig = "camreal";
    let port = {
        let probe = UdpSocket::bind("127.0.0.1:0").expect("udp");
        probe.local_addr().expect("addr").port()
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let shipped =
        std::fs::read_to_string(repo_path("hil-rigs/rigs/camera-real.toml")).expect("rig");
    assert!(shipped.contains("bind = \"127.0.0.1:5005\""), "{shipped}");
    let file = dir.path().join("camera-real.toml");
    std::fs::write(
        &file,
        shipped.replace("127.0.0.1:5005", &format!("127.0.0.1:{port}")),
    )
    .expect("write rig");

    let mut args = s(&["rig", "up", &file.display().to_string(), "--side", "pc"]);
    args.extend(s(&["--node-theta", "45", "--loops", "1", "--seed", "3"]));
    args.extend(s(&["--duration-s", &RUN_S.to_string(), "--bus-rig", rig]));
    args.extend(s(&["--iox-prefix", &space.prefix, "--iox-root"]));
    args.push(space.root.path().display().to_string());
    let mut cmd = sailbench(&args);
    cmd.current_dir(env!("CARGO_MANIFEST_DIR"));
    let bench = Guard::spawn(cmd);

    // The STAr PC: one datagram for every third pose (about 17 Hz), its frame counter the
    // pose's step, from a camera chosen by x.
    let bus = Bus::open(&space.config(rig), "star-pc").expect("bus");
    let node = Node::new(&bus, "star-pc").expect("node");
    let mut poses = node.subscriber(POSE).expect("pose");
    let mut nav = node.subscriber(NAV).expect("nav");
    let mut fixes = node.subscriber(CAMERA_FIX).expect("fix");
    let tx = UdpSocket::bind("127.0.0.1:0").expect("udp");
    let (mut sent, mut leg_changes, mut tacks) = (0u32, 0u32, 0u32);
    let mut last_leg = None;
    let mut pose_at = std::collections::HashMap::new();
    let mut delays_ms = Vec::new();
    let (mut first, mut last) = (None, None);
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs_f64(RUN_S + 60.0) {
        let mut idle = true;
        while let Some(p) = poses.try_recv().expect("pose") {
            idle = false;
            let step = p.header.time_ns / 20_000_000;
            first.get_or_insert((p.x_m, p.y_m));
            last = Some((p.x_m, p.y_m, p.header.time_ns));
            if step % 3 == 0 {
                let camera =
                    ((p.x_m / 8.0 * 3.0).clamp(0.0, 2.0) as u32) * 2 + u32::from(p.y_m > 6.0);
                let d = format!("{:.4},{:.4},0.95,{step},{camera}", p.x_m, p.y_m);
                tx.send_to(d.as_bytes(), ("127.0.0.1", port)).expect("send");
                pose_at.insert(step as u32, p.header.time_ns);
                sent += 1;
            }
        }
        while let Some(f) = fixes.try_recv().expect("fix") {
            if let Some(t) = pose_at.get(&f.frame_id) {
                delays_ms.push((f.header.time_ns as f64 - *t as f64) / 1e6);
            }
        }
        while let Some(n) = nav.try_recv().expect("nav") {
            idle = false;
            if last_leg.is_some_and(|l| l != n.leg) {
                leg_changes += 1;
            }
            last_leg = Some(n.leg);
            tacks = tacks.max(n.tack_count);
        }
        if last.is_some_and(|(_, _, t)| t as f64 / 1e9 >= RUN_S - 1.0) {
            break;
        }
        if idle {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let out = bench.wait_output(Duration::from_secs(90));
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "rig up failed:\n{stdout}\n{stderr}");

    let (x0, y0) = first.expect("no pose on the bus");
    let (x1, y1, t1) = last.expect("pose");
    delays_ms.sort_by(f64::total_cmp);
    let pct = |q: f64| delays_ms[((delays_ms.len() - 1) as f64 * q) as usize];
    assert!(!delays_ms.is_empty(), "no fix came back:\n{stdout}");
    eprintln!(
        "camera-real: {sent} datagrams sent, {} fixes back, fix stamp minus pose time p50 {:.1} ms p95 {:.1} ms; \
         {:.1} m from the start after {:.1} s, {tacks} tacks, {leg_changes} leg changes",
        delays_ms.len(),
        pct(0.5),
        pct(0.95),
        (x1 - x0).hypot(y1 - y0),
        t1 as f64 / 1e9
    );
    // Every datagram that reached the link became a fix (none was refused).
    assert!(
        stdout.contains("star-link: published") && stdout.contains("dropped 0 bad"),
        "{stdout}"
    );
    // Steering on those positions, the boat got round the course's first turns.
    assert!(
        tacks >= 1 && leg_changes >= 1,
        "no tack on the STAr positions ({tacks} tacks, {leg_changes} leg changes):\n{stdout}\n{stderr}"
    );
}
