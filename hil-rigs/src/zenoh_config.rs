//! The zenoh settings a rig's processes run with: TLS identity, lease, and on the PC's
//! router the access rules of [`crate::acl`].

use std::path::Path;

use crate::rig::ZenohSpec;
use crate::SailError;

fn path_json(p: &Path) -> Result<String, SailError> {
    let abs = std::path::absolute(p)
        .map_err(|e| SailError::Setup(format!("certificate path {}: {e}", p.display())))?;
    let s = abs.display().to_string();
    if s.contains('"') || s.contains('\\') {
        return Err(SailError::Setup(format!(
            "certificate path {s:?}: expected a path without quotes or backslashes"
        )));
    }
    Ok(format!("\"{s}\""))
}

/// zenoh's `transport/link/tls` section (the `tls/` and `quic/` links) for the identity
/// `ident` of `sailbench certs` in `dir`.
pub fn tls_json5(dir: &Path, ident: &str, mutual: bool) -> Result<String, SailError> {
    let ca = path_json(&dir.join("ca.pem"))?;
    let cert = path_json(&dir.join(format!("{ident}.pem")))?;
    let key = path_json(&dir.join(format!("{ident}-key.pem")))?;
    Ok(format!(
        r#"{{ root_ca_certificate: {ca}, listen_certificate: {cert}, listen_private_key: {key},
              connect_certificate: {cert}, connect_private_key: {key}, enable_mtls: {mutual},
              verify_name_on_connect: true }}"#
    ))
}

/// A zenoh JSON5 config for one process: `ident` is the certificate name in `certs`
/// (pc, pi or router); `acl` the access_control section (router only).
pub fn session_json5(
    z: &ZenohSpec,
    certs: Option<&Path>,
    ident: &str,
    acl: Option<String>,
    connect_timeout_ms: u64,
) -> Result<String, SailError> {
    let mut tls = String::new();
    if let (Some(t), Some(dir)) = (&z.tls, certs) {
        tls = format!(", tls: {}", tls_json5(dir, ident, t.mutual)?);
    }
    let lease = z.lease_ms;
    let acl = acl
        .map(|a| format!(", access_control: {a}"))
        .unwrap_or_default();
    // A client started before the router keeps trying for the rig's timeout.
    let connect = format!(
        "connect: {{ timeout_ms: {connect_timeout_ms}, retry: {{ period_init_ms: 200, period_max_ms: 1000, period_increase_factor: 2 }} }}"
    );
    Ok(format!(
        "{{ {connect}, transport: {{ link: {{ tx: {{ lease: {lease}, keep_alive: 4 }}{tls} }} }}{acl} }}\n"
    ))
}
