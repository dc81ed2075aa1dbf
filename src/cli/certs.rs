//! `sailbench certs`: a CA and the TLS certificates of a rig's machines (rcgen).
//!
//! `<out>/ca.pem` (and `ca-key.pem`, keep it off the boat), then for pc, pi and router:
//! `<name>.pem` and `<name>-key.pem`, common name `sailbench-<name>`, usable as TLS server
//! and client (mutual TLS), valid for the `--host` names and addresses.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

/// `sailbench certs`.
#[derive(Args, Debug)]
pub struct CertsArgs {
    /// Directory to write the files to (created).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Host names or IP addresses the certificates are valid for (repeatable); the PC's
    /// lab address goes here.
    #[arg(long = "host", default_values_t = ["127.0.0.1".to_string(), "localhost".to_string()])]
    pub hosts: Vec<String>,
    /// Identities to make (common name `sailbench-<name>`).
    #[arg(long = "name", default_values_t = ["pc".to_string(), "pi".to_string(), "router".to_string()])]
    pub names: Vec<String>,
}

fn write(path: &Path, text: &str, secret: bool) -> anyhow::Result<()> {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .mode(if secret { 0o600 } else { 0o644 })
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    f.write_all(text.as_bytes())?;
    Ok(())
}

pub fn certs(a: CertsArgs) -> anyhow::Result<()> {
    for line in make(&a.out, &a.hosts, &a.names)? {
        println!("{line}");
    }
    println!(
        "wrote the CA and {} certificates to {}",
        a.names.len(),
        a.out.display()
    );
    Ok(())
}

/// Writes the CA and one certificate per name to `out`; returns a line per certificate.
pub fn make(out: &Path, hosts: &[String], names: &[String]) -> anyhow::Result<Vec<String>> {
    for n in names {
        if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
            anyhow::bail!("--name {n:?}: expected letters, digits and '-'");
        }
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut ca = CertificateParams::new(Vec::<String>::new())?;
    ca.is_ca = IsCa::Ca(BasicConstraints::Unconstrained);
    ca.distinguished_name
        .push(DnType::CommonName, "sailbench rig CA");
    ca.key_usages = vec![
        KeyUsagePurpose::DigitalSignature,
        KeyUsagePurpose::KeyCertSign,
        KeyUsagePurpose::CrlSign,
    ];
    let ca_key = KeyPair::generate()?;
    let ca_cert = ca.self_signed(&ca_key)?;
    write(&out.join("ca.pem"), &ca_cert.pem(), false)?;
    write(&out.join("ca-key.pem"), &ca_key.serialize_pem(), true)?;
    let issuer = Issuer::new(ca, ca_key);
    let mut lines = Vec::new();
    for name in names {
        let mut p = CertificateParams::new(hosts.to_vec())
            .with_context(|| format!("--host {hosts:?}: expected host names or addresses"))?;
        let cn = format!("sailbench-{name}");
        p.distinguished_name.push(DnType::CommonName, cn.as_str());
        p.use_authority_key_identifier_extension = true;
        p.key_usages = vec![
            KeyUsagePurpose::DigitalSignature,
            KeyUsagePurpose::KeyEncipherment,
        ];
        p.extended_key_usages = vec![
            ExtendedKeyUsagePurpose::ServerAuth,
            ExtendedKeyUsagePurpose::ClientAuth,
        ];
        let key = KeyPair::generate()?;
        let cert = p.signed_by(&key, &issuer)?;
        write(&out.join(format!("{name}.pem")), &cert.pem(), false)?;
        write(
            &out.join(format!("{name}-key.pem")),
            &key.serialize_pem(),
            true,
        )?;
        lines.push(format!(
            "{name}: common name {cn}, valid for {}",
            hosts.join(", ")
        ));
    }
    Ok(lines)
}
