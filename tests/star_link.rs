//! The real STAr PC's UDP datagrams arrive on the bus as camera fixes; bad ones are
//! counted and dropped.

use crate::common;

use std::net::UdpSocket;
use std::time::Duration;

use common::*;
use sailbench_bus::{Bus, Node};
use sailbench_bus_schema::CAMERA_FIX;

#[test]
fn star_datagrams_become_camera_fixes() {
    let space = IoxSpace::new("star");
    let port = free_port();
    let mut args = s(&["star-link", "--count", "3", "--duration-s", "30", "--udp"]);
    args.push(format!("127.0.0.1:{port}"));
    args.extend(space.flags("lab"));
    let link = Guard::spawn(sailbench(&args));

    let bus = Bus::open(&space.config("lab"), "test-star").expect("bus");
    let node = Node::new(&bus, "test-star").expect("node");
    let mut fixes = node.subscriber(CAMERA_FIX).expect("sub");
    let tx = UdpSocket::bind("127.0.0.1:0").expect("udp");
    // Keep sending until the link is up and has published what we sent.
    let mut got = Vec::new();
    let ok = wait_for(Duration::from_secs(20), || {
        tx.send_to(b"not,a,fix", ("127.0.0.1", port)).ok()?;
        tx.send_to(b"2.5,6.25,0.8,77,4", ("127.0.0.1", port)).ok()?;
        std::thread::sleep(Duration::from_millis(50));
        while let Some(f) = fixes.try_recv().expect("recv") {
            got.push(f);
        }
        (got.len() >= 3).then_some(())
    });
    assert!(ok.is_some(), "no fixes arrived");
    let f = got[0];
    assert_eq!(
        (f.x_m, f.y_m, f.quality, f.frame_id, f.camera, f.valid),
        (2.5, 6.25, 0.8, 77, 4, true)
    );
    let out = succeeded(link.wait_output(Duration::from_secs(20)));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("published 3 fixes"), "{text}");
    assert!(
        !text.contains("dropped 0 "),
        "the bad datagrams were not counted: {text}"
    );
}
