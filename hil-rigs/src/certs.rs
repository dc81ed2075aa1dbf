//! Checks a certificate directory of `sailbench certs` before zenoh reads it: zenoh's own
//! errors for a missing, empty or damaged PEM file name no file. Per identity (`pc`, `pi`,
//! `router`): `<name>.pem` holds a certificate, `<name>-key.pem` its private key (the pair
//! matches), the certificate is signed by `ca.pem`'s CA and valid now, and its common name
//! is the one the access rules expect. [`make`] writes such a directory (rcgen): a CA and one
//! certificate per identity.

use std::path::{Path, PathBuf};

use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
    KeyUsagePurpose,
};

use x509_parser::certificate::X509Certificate;
use x509_parser::prelude::FromDer;

/// A certificate file that cannot serve.
#[derive(Debug, thiserror::Error)]
#[error("{}: expected {expected}", file.display())]
pub struct CertError {
    /// The file.
    pub file: PathBuf,
    /// What was expected (and what was found).
    pub expected: String,
}

fn bad(file: &Path, expected: impl Into<String>) -> CertError {
    CertError {
        file: file.to_path_buf(),
        expected: expected.into(),
    }
}

/// A certificate or key file, through the one bounded reader of regular files: a FIFO or a
/// device in its place is refused, not read for ever.
fn read(file: &Path) -> Result<Vec<u8>, CertError> {
    sailbench_params::read_bytes(file).map_err(|e| bad(file, format!("a readable file ({e})")))
}

/// The DER certificates of a PEM file; at least one.
fn certs_of(file: &Path) -> Result<Vec<Vec<u8>>, CertError> {
    let bytes = read(file)?;
    let mut rd = bytes.as_slice();
    let mut out = Vec::new();
    for item in rustls_pemfile::certs(&mut rd) {
        let der = item.map_err(|e| bad(file, format!("PEM certificates ({e})")))?;
        out.push(der.as_ref().to_vec());
    }
    if out.is_empty() {
        return Err(bad(
            file,
            "a PEM certificate (a -----BEGIN CERTIFICATE----- block), found none",
        ));
    }
    Ok(out)
}

fn parse<'a>(file: &Path, der: &'a [u8]) -> Result<X509Certificate<'a>, CertError> {
    X509Certificate::from_der(der)
        .map(|(_, c)| c)
        .map_err(|e| bad(file, format!("an X.509 certificate ({e})")))
}

fn common_name(c: &X509Certificate<'_>) -> Option<String> {
    c.subject()
        .iter_common_name()
        .next()
        .and_then(|cn| cn.as_str().ok())
        .map(str::to_string)
}

/// What one identity's certificate must be.
#[derive(Debug, Clone)]
pub struct Identity {
    /// File stem: `<name>.pem`, `<name>-key.pem`.
    pub name: String,
    /// The common names the access rules accept for it (empty: any).
    pub common_names: Vec<String>,
}

/// Checks `dir/ca.pem` and the files of every identity of `required`; of `optional`, those
/// whose certificate or key is there (at least one of `optional` must be, when `required`
/// is empty).
pub fn check_dir(
    dir: &Path,
    required: &[Identity],
    optional: &[Identity],
) -> Result<(), CertError> {
    let ca_file = dir.join("ca.pem");
    let ca_ders = certs_of(&ca_file)?;
    let ca = parse(&ca_file, &ca_ders[0])?;
    if !ca.is_ca() {
        return Err(bad(
            &ca_file,
            "a CA certificate (basic constraints CA), found an end-entity certificate",
        ));
    }
    let present = |i: &Identity| {
        dir.join(format!("{}.pem", i.name)).exists()
            || dir.join(format!("{}-key.pem", i.name)).exists()
    };
    let chosen: Vec<&Identity> = optional.iter().filter(|i| present(i)).collect();
    if required.is_empty() && chosen.is_empty() {
        let names: Vec<String> = optional
            .iter()
            .map(|i| format!("{0}.pem and {0}-key.pem", i.name))
            .collect();
        return Err(bad(
            dir,
            format!(
                "next to ca.pem the files of an identity: {} (make them with `sailbench certs --out {}`)",
                names.join(", or "),
                dir.display()
            ),
        ));
    }
    for id in required.iter().chain(chosen) {
        check_identity(dir, id, &ca)?;
    }
    Ok(())
}

fn check_identity(dir: &Path, id: &Identity, ca: &X509Certificate<'_>) -> Result<(), CertError> {
    let cert_file = dir.join(format!("{}.pem", id.name));
    let key_file = dir.join(format!("{}-key.pem", id.name));
    let ders = certs_of(&cert_file)?;
    let cert = parse(&cert_file, &ders[0])?;
    let key_bytes = read(&key_file)?;
    let key_text = String::from_utf8(key_bytes.clone())
        .map_err(|_| bad(&key_file, "a PEM private key (text), found binary data"))?;
    let mut rd = key_bytes.as_slice();
    match rustls_pemfile::private_key(&mut rd) {
        Ok(Some(_)) => {}
        Ok(None) => {
            return Err(bad(
                &key_file,
                "a PEM private key (a -----BEGIN PRIVATE KEY----- block), found none",
            ))
        }
        Err(e) => return Err(bad(&key_file, format!("a PEM private key ({e})"))),
    }
    let key = rcgen::KeyPair::from_pem(&key_text)
        .map_err(|e| bad(&key_file, format!("a private key this bench can use ({e})")))?;
    if key.public_key_raw() != cert.public_key().subject_public_key.data.as_ref() {
        return Err(bad(
            &key_file,
            format!(
                "the private key of {} (this key belongs to another certificate)",
                cert_file.display()
            ),
        ));
    }
    if cert.issuer() != ca.subject() || cert.verify_signature(Some(ca.public_key())).is_err() {
        return Err(bad(
            &cert_file,
            format!(
                "a certificate signed by the CA of {} (issued by {})",
                dir.join("ca.pem").display(),
                cert.issuer()
            ),
        ));
    }
    if !cert.validity().is_valid() {
        return Err(bad(
            &cert_file,
            format!(
                "a certificate valid now (valid from {} to {})",
                cert.validity().not_before,
                cert.validity().not_after
            ),
        ));
    }
    let cn = common_name(&cert);
    if !id.common_names.is_empty() && !cn.as_ref().is_some_and(|c| id.common_names.contains(c)) {
        return Err(bad(
            &cert_file,
            format!(
                "the common name {} (the access rules' [zenoh.acl]), found {}",
                id.common_names.join(" or "),
                cn.as_deref().unwrap_or("none")
            ),
        ));
    }
    Ok(())
}

/// Why `sailbench certs` could not make a directory of certificates.
#[derive(Debug, thiserror::Error)]
pub enum MakeError {
    /// A name that cannot be an identity.
    #[error("--name {0}")]
    Name(String),
    /// A file of an earlier run is there.
    #[error("{} exists: `sailbench certs` would replace it (and a new CA makes the certificates of the old one untrusted); pass --force to replace the files in {}, or choose another --out", file.display(), dir.display())]
    Exists {
        /// The file.
        file: PathBuf,
        /// The directory.
        dir: PathBuf,
    },
    /// A file or the directory cannot be written.
    #[error("cannot write {}: {source}", file.display())]
    Write {
        /// The file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The hosts are not names or addresses a certificate can hold.
    #[error("--host {hosts:?}: expected host names or addresses ({source})")]
    Hosts {
        /// The hosts.
        hosts: Vec<String>,
        /// rcgen's reason.
        source: rcgen::Error,
    },
    /// rcgen could not make a key or a certificate.
    #[error("cannot make a certificate: {0}")]
    Rcgen(#[from] rcgen::Error),
}

/// Writes `text` to `path`; unless `replace`, only if no file is there (checked by the open
/// itself, so nothing is overwritten even if the file appeared after the check in `make`).
fn write(path: &Path, text: &str, secret: bool, replace: bool) -> Result<(), MakeError> {
    use std::io::Write as _;
    use std::os::unix::fs::OpenOptionsExt as _;
    std::fs::OpenOptions::new()
        .write(true)
        .create(replace)
        .create_new(!replace)
        .truncate(replace)
        .mode(if secret { 0o600 } else { 0o644 })
        .open(path)
        .and_then(|mut f| f.write_all(text.as_bytes()))
        .map_err(|source| MakeError::Write {
            file: path.to_path_buf(),
            source,
        })
}

/// Writes the CA and one certificate per name to `out`; returns a line per certificate.
/// Unless `force`, refuses (writing nothing) when any of those files exists.
pub fn make(
    out: &Path,
    hosts: &[String],
    names: &[String],
    force: bool,
) -> Result<Vec<String>, MakeError> {
    for (i, n) in names.iter().enumerate() {
        if !sailbench_bus::config::is_plain_name(n, &['-']) {
            return Err(MakeError::Name(format!(
                "{n:?}: expected letters, digits and '-'"
            )));
        }
        if names[..i].contains(n) {
            return Err(MakeError::Name(format!("{n} is given twice")));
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
            return Err(MakeError::Exists {
                file: out.join(f),
                dir: out.to_path_buf(),
            });
        }
    }
    std::fs::create_dir_all(out).map_err(|source| MakeError::Write {
        file: out.to_path_buf(),
        source,
    })?;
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
        let mut p = CertificateParams::new(hosts.to_vec()).map_err(|source| MakeError::Hosts {
            hosts: hosts.to_vec(),
            source,
        })?;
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
