//! How zenoh's access control matches a key against an allow rule, on which the rig's
//! rules rely: a message is granted when an allow rule's key expression includes the
//! message's key expression. So an allow on the exact key `X` grants a put on `X` only: a
//! put on `X/*`, `X/**`, `**`, a `$*` chunk or any other wildcard that matches `X` is denied,
//! and the subscriber never sees it. A router and two clients in this process, on loopback
//! (subjects by zenoh id, so no certificates are needed).

use std::time::Duration;

use zenoh::{Config, Wait};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free port")
}

fn config(text: &str) -> Config {
    Config::from_json5(text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn an_allow_on_an_exact_key_grants_no_wildcard_put_that_matches_it() {
    let port = free_port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let acl = r#"{ enabled: true, default_permission: "deny",
      rules: [
        { id: "put-x", permission: "allow", flows: ["ingress"], messages: ["put"],
          key_exprs: ["acltest/motor/cmd"] },
        { id: "read", permission: "allow", flows: ["ingress", "egress"],
          messages: ["declare_subscriber", "put"], key_exprs: ["acltest/**"] }
      ],
      subjects: [ { id: "writer", zids: ["a1"] }, { id: "reader", zids: ["b2"] } ],
      policies: [
        { rules: ["put-x"], subjects: ["writer"] },
        { rules: ["read"], subjects: ["reader"] }
      ] }"#;
    let router = zenoh::open(config(&format!(
        r#"{{ mode: "router", listen: {{ endpoints: ["{ep}"] }},
             scouting: {{ multicast: {{ enabled: false }} }}, access_control: {acl} }}"#
    )))
    .wait()
    .expect("router");
    let client = |zid: &str| {
        zenoh::open(config(&format!(
            r#"{{ id: "{zid}", mode: "client", connect: {{ endpoints: ["{ep}"] }},
                 scouting: {{ multicast: {{ enabled: false }} }} }}"#
        )))
        .wait()
        .expect("client")
    };
    let writer = client("a1");
    let reader = client("b2");
    let sub = reader
        .declare_subscriber("acltest/**")
        .wait()
        .expect("subscriber");

    // The exact key goes through (retry until the subscriber's route is there).
    // At most 100 tries of 100 ms.
    let mut through = false;
    for _ in 0..100 {
        if through {
            break;
        }
        writer
            .put("acltest/motor/cmd", "exact")
            .wait()
            .expect("put");
        through = sub
            .recv_timeout(Duration::from_millis(100))
            .ok()
            .flatten()
            .is_some();
    }
    assert!(through, "the put on the allowed exact key never arrived");
    while sub.try_recv().ok().flatten().is_some() {}

    let wild = [
        "acltest/motor/*",
        "acltest/*/cmd",
        "acltest/**",
        "**",
        "acltest/motor/**",
        "acltest/mo$*/cmd",
        "acltest/motor/cmd/**",
        "acltest/motor/cmd/*",
    ];
    for key in wild {
        writer.put(key, key).wait().expect("put");
    }
    // A put after them on the allowed key: once it is here, the earlier ones would be too.
    writer.put("acltest/motor/cmd", "last").wait().expect("put");
    let mut got = Vec::new();
    for _ in 0..100 {
        if let Ok(Some(s)) = sub.recv_timeout(Duration::from_millis(100)) {
            let body = String::from_utf8_lossy(&s.payload().to_bytes()).into_owned();
            let last = body == "last";
            got.push((s.key_expr().to_string(), body));
            if last {
                break;
            }
        }
    }
    assert_eq!(
        got,
        [("acltest/motor/cmd".to_string(), "last".to_string())],
        "wildcard puts got through an exact allow rule"
    );
    drop((writer, reader, router));
}
