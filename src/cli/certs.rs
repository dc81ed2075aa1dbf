//! `sailbench certs`: a CA and the TLS certificates of a rig's machines (rcgen).
//!
//! `<out>/ca.pem` (and `ca-key.pem`, keep it off the boat), then for pc, pi and router:
//! `<name>.pem` and `<name>-key.pem`, common name `sailbench-<name>`, usable as TLS server
//! and client (mutual TLS), valid for the `--host` names and addresses. Files already there
//! are left alone unless `--force`: a new CA makes every certificate of the old one
//! (say, the one on the Pi) untrusted, and the old keys are gone.

use std::path::PathBuf;

use clap::Args;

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

pub fn certs(a: CertsArgs) -> anyhow::Result<()> {
    for line in sailbench_rigs::certs::make(&a.out, &a.hosts, &a.names, a.force)? {
        println!("{line}");
    }
    println!(
        "wrote the CA and {} certificates to {}",
        a.names.len(),
        a.out.display()
    );
    Ok(())
}
