//! `sailbench certs`: a CA and the TLS certificates of a rig's machines (rcgen).
//!
//! `<out>/ca.pem` (and `ca-key.pem`, keep it off the boat), then for pc, pi and router:
//! `<name>.pem` and `<name>-key.pem`, common name `sailbench-<name>`, usable as TLS server
//! and client (mutual TLS), valid for the `--host` names and addresses. Files already there
//! are left alone unless `--force`: a new CA makes every certificate of the old one
//! (say, the one on the Pi) untrusted, and the old keys are gone.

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
    /// Replace the files of an earlier run in `--out` (a new CA and new keys: copy them to
    /// the Pi again).
    #[arg(long)]
    pub force: bool,
}

/// Writes `text` to `path`; unless `replace`, only if no file is there (checked by the open
/// itself, so nothing is overwritten even if the file appeared after the check in `make`).
fn write(path: &Path, text: &str, secret: bool, replace: bool) -> anyhow::Result<()> {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create(replace)
        .create_new(!replace)
        .truncate(replace)
        .mode(if secret { 0o600 } else { 0o644 })
        .open(path)
        .with_context(|| format!("cannot write {}", path.display()))?;
    f.write_all(text.as_bytes())?;
    Ok(())
}

pub fn certs(a: CertsArgs) -> anyhow::Result<()> {
    for line in make(&a.out, &a.hosts, &a.names, a.force)? {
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
/// Unless `force`, refuses (writing nothing) when any of those files exists.
pub fn make(
    out: &Path,
    hosts: &[String],
    names: &[String],
    force: bool,
) -> anyhow::Result<Vec<String>> {
    for (i, n) in names.iter().enumerate() {
        if n.is_empty() || !n.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') {
            anyhow::bail!("--name {n:?}: expected letters, digits and '-'");
        }
        if names[..i].contains(n) {
            anyhow::bail!("--name {n} is given twice");
        }
    }
    let mut files = vec!["ca.pem".to_string(), "ca-key.pem".to_string()];
    for n in names {
        files.extend([format!("{n}.pem"), format!("{n}-key.pem")]);
    }
    if !force {
        // symlink_metadata: a dangling link is a file that would be written through, too.
        if let Some(f) = files
            .iter()
            .find(|f| out.join(f).symlink_metadata().is_ok())
        {
            anyhow::bail!(
                "{} exists: `sailbench certs` would replace it (and a new CA makes the certificates of \
                 the old one untrusted); pass --force to replace the files in {}, or choose \
                 another --out",
                out.join(f).display(),
                out.display()
            );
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
    write(&out.join("ca.pem"), &ca_cert.pem(), false, force)?;
    write(
        &out.join("ca-key.pem"),
        &ca_key.serialize_pem(),
        true,
        force,
    )?;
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
        write(&out.join(format!("{name}.pem")), &cert.pem(), false, force)?;
        write(
            &out.join(format!("{name}-key.pem")),
            &key.serialize_pem(),
            true,
            force,
        )?;
        lines.push(format!(
            "{name}: common name {cn}, valid for {}",
            hosts.join(", ")
        ));
    }
    Ok(lines)
}
