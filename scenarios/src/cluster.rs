//! Campaigns on a cluster: the Slurm job-array script and the Kubernetes Indexed Job that
//! sail a campaign's shards ([`crate::shard`]), one shard per task, and the job that
//! merges them.
//!
//! Both lay the shared directory `out` out the same way: `out/shards/<K>/` is shard `K/N`
//! (a campaign directory that resumes, so a requeued or retried task carries on), and the
//! merge writes the campaign into `out` itself, as `sailbench campaign --out out` on one
//! machine would. `out/slurm/` holds the Slurm scripts and their logs.

use std::path::{Path, PathBuf};

use serde_json::json;

use crate::plan::Campaign;
use crate::shard::Assignment;

/// Why the scripts or manifests could not be made or submitted.
#[derive(Debug, thiserror::Error)]
pub enum ClusterError {
    /// An option's value cannot go into the script or manifest.
    #[error("{option} {value:?}: expected {expected}")]
    Option {
        /// The option, e.g. `--tasks`.
        option: String,
        /// Its value.
        value: String,
        /// What it must be.
        expected: String,
    },
    /// Writing a script failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A path given that cannot be made absolute, or a default that cannot be derived.
    #[error("{0}")]
    Path(String),
    /// `sbatch` failed or said something else than a job id.
    #[error("{command}: {message}")]
    Submit {
        /// The command line.
        command: String,
        /// What went wrong, with its output.
        message: String,
    },
}

fn option(option: &str, value: impl ToString, expected: impl Into<String>) -> ClusterError {
    ClusterError::Option {
        option: option.into(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// Quotes `s` for a POSIX shell.
pub fn sh_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Checks the task count against the campaign: 1..=runs (each task sails a shard of at
/// least one run; fewer tasks than runs keep the scheduler's overhead small).
fn check_tasks(c: &Campaign, tasks: usize) -> Result<Assignment, ClusterError> {
    Assignment::of(c, tasks).map_err(|e| {
        option(
            "--tasks",
            tasks,
            format!(
                "1..={} tasks ({e}); a few runs per task keep the scheduler's overhead small",
                c.runs.len().max(1)
            ),
        )
    })
}

/// The one check of every value either engine writes into a generated script or manifest
/// (an option, a path, a name): it must not hold a character that would end the line it is
/// written on or change how the line reads. That is every control character (the line
/// breaks `\n`, `\r`, NEL and the rest of C0 and C1, DEL), the line and paragraph separators
/// U+2028 and U+2029 (line breaks to YAML 1.1, which the manifest is read as), the byte-order
/// mark U+FEFF, and the bidirectional overrides and isolates (U+202A..U+202E,
/// U+2066..U+2069), which make a line show other text than it holds. A line break would let
/// the value start a line of its own: a third YAML document in the manifest (a privileged
/// Pod, say), or an `#SBATCH` line or a command in the Slurm script. What else a value must
/// be (a DNS label, `#SBATCH`-safe, absolute) each engine checks after this.
pub fn embeddable<'a>(name: &str, value: &'a str) -> Result<&'a str, ClusterError> {
    let bad = |c: char| {
        c.is_control()
            || matches!(
                c,
                '\u{2028}' | '\u{2029}' | '\u{feff}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}'
            )
    };
    match value.char_indices().find(|(_, c)| bad(*c)) {
        None => Ok(value),
        Some((at, c)) => Err(option(
            name,
            value,
            format!(
                "a value without control characters, line breaks or bidirectional overrides \
                 (it is written into a generated script or manifest; found U+{:04X} at byte {at})",
                u32::from(c)
            ),
        )),
    }
}

/// A path as UTF-8 text, checked by [`embeddable`].
fn utf8<'a>(name: &str, p: &'a Path) -> Result<&'a str, ClusterError> {
    let s = p
        .to_str()
        .ok_or_else(|| option(name, p.display(), "a path in UTF-8"))?;
    embeddable(name, s)
}

/// `text` as comment lines of a script or manifest: every line starts with `# `, whatever
/// `text` holds (a line break of YAML's or the shell's starts another comment line, never a
/// line of content). The values in it have passed [`embeddable`] already; this keeps a
/// comment a comment even so.
fn comment(text: &str) -> String {
    let mut out = String::new();
    for line in text.split(['\n', '\r', '\u{85}', '\u{2028}', '\u{2029}']) {
        out.push_str(if line.is_empty() { "#" } else { "# " });
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn absolute(name: &str, p: &Path) -> Result<(), ClusterError> {
    if p.is_absolute() {
        Ok(())
    } else {
        Err(option(name, p.display(), "an absolute path"))
    }
}

/// What the Slurm scripts run.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// The scenario file, absolute (the nodes read it from the shared file system).
    pub scenario: PathBuf,
    /// The shared directory, absolute.
    pub out: PathBuf,
    /// Array tasks: shards.
    pub tasks: usize,
    /// `--partition`, if any.
    pub partition: Option<String>,
    /// CPUs per task (`--cpus-per-task`; the shard sails this many runs at once).
    pub cpus_per_task: u32,
    /// `--time` of each task, if any (Slurm's format, e.g. `2:00:00`).
    pub time: Option<String>,
    /// The sailbench binary, absolute, as the nodes see it.
    pub sailbench: PathBuf,
}

/// `p` as an absolute path (a relative one from the working directory).
pub fn absolute_path(p: &Path) -> Result<PathBuf, ClusterError> {
    std::path::absolute(p)
        .map_err(|e| ClusterError::Path(format!("{}: cannot make it absolute: {e}", p.display())))
}

impl SlurmOptions {
    /// The same options with the binary, the shared directory and the scenario absolute
    /// (the nodes run them from elsewhere).
    pub fn absolute(self) -> Result<Self, ClusterError> {
        Ok(SlurmOptions {
            sailbench: absolute_path(&self.sailbench)?,
            out: absolute_path(&self.out)?,
            scenario: absolute_path(&self.scenario)?,
            ..self
        })
    }
}

/// The two Slurm batch scripts.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmScripts {
    /// The job array: one shard per `SLURM_ARRAY_TASK_ID`.
    pub shards: String,
    /// The merge, submitted with `--dependency=afterok:<the array's job id>`.
    pub merge: String,
}

/// Characters an `#SBATCH` line takes without quoting.
fn sbatch_safe(option_name: &str, s: &str) -> Result<(), ClusterError> {
    if s.is_empty()
        || !s
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        return Err(option(
            option_name,
            s,
            "letters, digits and / . _ - + = : , @ only (it goes into an #SBATCH line)",
        ));
    }
    Ok(())
}

/// The job-array and merge scripts of `campaign` (see the module's documentation).
pub fn slurm_scripts(c: &Campaign, o: &SlurmOptions) -> Result<SlurmScripts, ClusterError> {
    check_tasks(c, o.tasks)?;
    // Every value the scripts hold passes the one check of both engines first.
    let out = utf8("--out", &o.out)?;
    let scenario = utf8("scenario", &o.scenario)?;
    let exe = utf8("--sailbench", &o.sailbench)?;
    for (name, v) in [("--partition", &o.partition), ("--time", &o.time)] {
        if let Some(v) = v {
            embeddable(name, v)?;
        }
    }
    absolute("--out", &o.out)?;
    absolute("scenario", &o.scenario)?;
    absolute("--sailbench", &o.sailbench)?;
    sbatch_safe("--out", out)?;
    if let Some(p) = &o.partition {
        sbatch_safe("--partition", p)?;
    }
    if let Some(t) = &o.time {
        if t.is_empty()
            || !t
                .chars()
                .all(|c| c.is_ascii_digit() || c == ':' || c == '-')
        {
            return Err(option(
                "--time",
                t,
                "a Slurm time limit: minutes, or [days-]hours:minutes[:seconds]",
            ));
        }
    }
    if o.cpus_per_task == 0 || o.cpus_per_task > 4096 {
        return Err(option("--cpus-per-task", o.cpus_per_task, "1..=4096"));
    }
    let exe = sh_quote(exe);
    let scenario = sh_quote(scenario);
    let name = format!("sailbench-{}", c.scenario.name);
    let mut common = String::new();
    if let Some(p) = &o.partition {
        common.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    let n = o.tasks;
    let mut shards = format!(
        "#!/bin/bash\n{head}\
         #SBATCH --job-name={name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --requeue\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --cpus-per-task={cpus}\n\
         #SBATCH --output={out}/slurm/logs/shard-%a.out\n",
        head = comment(&format!(
            "Campaign '{scen}' ({runs} runs, fingerprint {fp}) as a Slurm job array: task K sails\n\
             shard K/{n} into {out}/shards/K. Written by `sailbench cluster slurm`.\n\
             Requeue-safe: a shard directory keeps every finished run, so a requeued task\n\
             resumes where it stopped. A failed run is recorded, not fatal: the merge reports it.",
            scen = c.scenario.name,
            runs = c.runs.len(),
            fp = c.fingerprint,
        )),
        last = n - 1,
        cpus = o.cpus_per_task,
    );
    shards.push_str(&common);
    if let Some(t) = &o.time {
        shards.push_str(&format!("#SBATCH --time={t}\n"));
    }
    shards.push_str(&format!(
        "set -eu\n\
         exec {exe} campaign {scenario} --out {out}/shards/\"$SLURM_ARRAY_TASK_ID\" \\\n  \
         --shard \"$SLURM_ARRAY_TASK_ID/{n}\" --jobs \"${{SLURM_CPUS_PER_TASK:-{cpus}}}\" --quiet\n",
        cpus = o.cpus_per_task
    ));
    let mut merge = format!(
        "#!/bin/bash\n{head}\
         #SBATCH --job-name={name}-merge\n\
         #SBATCH --kill-on-invalid-dep=yes\n\
         #SBATCH --output={out}/slurm/logs/merge.out\n",
        head = comment(&format!(
            "Merges the {n} shards of campaign '{scen}' into {out}, as one machine would have\n\
             written it. Submitted with --dependency=afterok:<the array's job id> by\n\
             `sailbench cluster slurm --submit`; run by hand after `sailbench campaign status`.",
            scen = c.scenario.name,
        )),
    );
    merge.push_str(&common);
    merge.push_str(&format!(
        "set -eu\nexec {exe} campaign merge {out}/shards --out {out}\n"
    ));
    Ok(SlurmScripts { shards, merge })
}

/// Where [`write_slurm`] put the scripts.
#[derive(Debug, Clone)]
pub struct SlurmFiles {
    /// The job-array script.
    pub shards: PathBuf,
    /// The merge script.
    pub merge: PathBuf,
}

impl SlurmFiles {
    /// What `cluster slurm` wrote for campaign `c` in `tasks` array tasks.
    pub fn text(&self, c: &Campaign, tasks: usize) -> String {
        format!(
            "campaign '{}': {} runs in {tasks} array tasks: {} and {}",
            c.scenario.name,
            c.runs.len(),
            self.shards.display(),
            self.merge.display()
        )
    }

    /// How to submit the scripts by hand.
    pub fn submit_hint(&self) -> String {
        format!(
            "submit: jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:$jid {}",
            self.shards.display(),
            self.merge.display()
        )
    }
}

/// How to follow a submitted campaign sailing into `out`.
pub fn watch_hint(out: &Path) -> String {
    format!(
        "watch: sailbench campaign status {}; the merge writes {}/summary.json",
        out.display(),
        out.display()
    )
}

/// Where the volume is mounted when `--mount` is not given: the parent of `out`.
pub fn default_mount(out: &Path) -> Result<PathBuf, ClusterError> {
    out.parent()
        .filter(|p| p.parent().is_some())
        .map(Path::to_path_buf)
        .ok_or_else(|| {
            ClusterError::Path(format!(
                "--out {}: expected a directory inside the volume's mount point (or give --mount)",
                out.display()
            ))
        })
}

/// The scenario as the containers see it when `--scenario-in-image` is not given: `file`.
pub fn default_scenario_in_image(file: &Path) -> Result<String, ClusterError> {
    file.to_str()
        .map(str::to_string)
        .ok_or_else(|| ClusterError::Path(format!("{}: expected a path in UTF-8", file.display())))
}

/// What `cluster k8s` wrote into `manifest` for campaign `c` in `tasks` indexes.
pub fn k8s_text(c: &Campaign, tasks: usize, manifest: &Path) -> String {
    format!(
        "campaign '{}': {} runs in {tasks} indexes: {} (kubectl apply -f {})",
        c.scenario.name,
        c.runs.len(),
        manifest.display(),
        manifest.display()
    )
}

/// Writes the scripts into `out/slurm/` (and makes `out/slurm/logs/`, which Slurm does not).
pub fn write_slurm(out: &Path, s: &SlurmScripts) -> Result<SlurmFiles, ClusterError> {
    let dir = out.join("slurm");
    let logs = dir.join("logs");
    std::fs::create_dir_all(&logs).map_err(|source| ClusterError::Io {
        path: logs.clone(),
        source,
    })?;
    let files = SlurmFiles {
        shards: dir.join("shards.sbatch"),
        merge: dir.join("merge.sbatch"),
    };
    for (p, text) in [(&files.shards, &s.shards), (&files.merge, &s.merge)] {
        std::fs::write(p, text).map_err(|source| ClusterError::Io {
            path: p.clone(),
            source,
        })?;
    }
    Ok(files)
}

/// The job id `sbatch --parsable` printed (`<id>` or `<id>;<cluster>`).
pub fn parse_job_id(stdout: &str) -> Option<String> {
    let line = stdout.lines().map(str::trim).find(|l| !l.is_empty())?;
    let id = line.split(';').next()?.trim();
    (!id.is_empty() && id.chars().all(|c| c.is_ascii_digit())).then(|| id.to_string())
}

fn sbatch(program: &str, args: &[String]) -> Result<String, ClusterError> {
    let command = format!("{program} {}", args.join(" "));
    let out = std::process::Command::new(program)
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| ClusterError::Submit {
            command: command.clone(),
            message: format!("cannot run it: {e} (is Slurm's client installed and on PATH?)"),
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(ClusterError::Submit {
            command,
            message: format!("{}: {}", out.status, stderr.trim()),
        });
    }
    parse_job_id(&stdout).ok_or_else(|| ClusterError::Submit {
        command,
        message: format!(
            "expected a job id on standard output, got {:?} ({})",
            stdout.trim(),
            stderr.trim()
        ),
    })
}

/// Submits the array, then the merge depending on it (`afterok`); returns both job ids.
/// `program` is `sbatch` (or its path).
pub fn submit_slurm(program: &str, files: &SlurmFiles) -> Result<(String, String), ClusterError> {
    let path = |p: &Path| p.display().to_string();
    let array = sbatch(program, &["--parsable".into(), path(&files.shards)])?;
    let merge = sbatch(
        program,
        &[
            "--parsable".into(),
            format!("--dependency=afterok:{array}"),
            path(&files.merge),
        ],
    )?;
    Ok((array, merge))
}

/// What the Kubernetes manifests run.
#[derive(Debug, Clone)]
pub struct K8sOptions {
    /// The scenario file as the containers see it (in the image, or on the shared volume).
    pub scenario: String,
    /// The shared directory, absolute, on the volume mounted at `mount`.
    pub out: PathBuf,
    /// Indexes: shards.
    pub tasks: usize,
    /// The container image.
    pub image: String,
    /// The sailbench binary in the image.
    pub sailbench: String,
    /// The PersistentVolumeClaim of the shared volume.
    pub claim: String,
    /// Where the volume is mounted in the containers.
    pub mount: PathBuf,
    /// Pods at once (default: every index).
    pub parallelism: Option<usize>,
    /// Retries of each index before it counts as failed (the others go on).
    pub backoff_limit_per_index: u32,
    /// CPUs per pod (the shard sails this many runs at once).
    pub cpus: u32,
    /// How long the merge waits for the shards, s.
    pub merge_wait_s: u64,
    /// Name of the Jobs (default: from the scenario's name).
    pub name: Option<String>,
}

/// A DNS-1123 label of at most `max` characters from `s`: lower case, `-` for the rest.
fn dns_label(s: &str, max: usize) -> String {
    let mut l: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    l.truncate(max);
    l.trim_matches('-').to_string()
}

fn is_dns_label(s: &str) -> bool {
    !s.is_empty()
        && s.len() <= 63
        && s.chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-')
        && !s.starts_with('-')
        && !s.ends_with('-')
}

/// The manifest: the Indexed Job of the shards and the merge Job, two YAML documents.
pub fn k8s_manifest(c: &Campaign, o: &K8sOptions) -> Result<String, ClusterError> {
    let assignment = check_tasks(c, o.tasks)?;
    // Every value the manifest holds passes the one check of both engines first.
    let out = utf8("--out", &o.out)?;
    let mount = utf8("--mount", &o.mount)?;
    for (name, v) in [
        ("--scenario-in-image", &o.scenario),
        ("--image", &o.image),
        ("--sailbench", &o.sailbench),
        ("--claim", &o.claim),
    ] {
        embeddable(name, v)?;
    }
    if let Some(n) = &o.name {
        embeddable("--name", n)?;
    }
    absolute("--out", &o.out)?;
    absolute("--mount", &o.mount)?;
    if o.mount.parent().is_none() {
        return Err(option(
            "--mount",
            o.mount.display(),
            "the volume's mount point, not /",
        ));
    }
    if !o.out.starts_with(&o.mount) || o.out == o.mount {
        return Err(option(
            "--out",
            o.out.display(),
            format!(
                "a directory inside the shared volume mounted at {} (--mount)",
                o.mount.display()
            ),
        ));
    }
    if o.image.is_empty() || o.image.chars().any(|c| c.is_whitespace() || c.is_control()) {
        return Err(option(
            "--image",
            &o.image,
            "an image reference without spaces",
        ));
    }
    if !o.sailbench.starts_with('/') {
        return Err(option(
            "--sailbench",
            &o.sailbench,
            "an absolute path in the image",
        ));
    }
    if !is_dns_label(&o.claim) {
        return Err(option(
            "--claim",
            &o.claim,
            "a PersistentVolumeClaim name: lower-case letters, digits and '-'",
        ));
    }
    if let Some(p) = o.parallelism {
        if p == 0 || p > o.tasks {
            return Err(option("--parallelism", p, format!("1..={}", o.tasks)));
        }
    }
    if o.cpus == 0 || o.cpus > 4096 {
        return Err(option("--cpus", o.cpus, "1..=4096"));
    }
    if o.backoff_limit_per_index > 1000 {
        return Err(option(
            "--backoff-limit-per-index",
            o.backoff_limit_per_index,
            "0..=1000",
        ));
    }
    // Job names are labels of at most 63 characters; an Indexed Job's pods are named
    // <job>-<index>-<5 random>, so the base leaves room for "-shards".
    let base = match &o.name {
        Some(n) if is_dns_label(n) && n.len() <= 50 => n.clone(),
        Some(n) => {
            return Err(option(
                "--name",
                n,
                "1..=50 lower-case letters, digits and '-' (a DNS label), not starting or \
                 ending with '-'",
            ))
        }
        None => dns_label(&format!("sailbench-{}", c.scenario.name), 50),
    };
    let n = o.tasks;
    let exe = sh_quote(&o.sailbench);
    let shard_cmd = format!(
        "exec {exe} campaign {} --out {}/shards/\"$JOB_COMPLETION_INDEX\" --shard \
         \"$JOB_COMPLETION_INDEX/{n}\" --jobs {} --quiet",
        sh_quote(&o.scenario),
        sh_quote(out),
        o.cpus
    );
    let labels = json!({
        "app.kubernetes.io/name": "sailbench",
        "app.kubernetes.io/component": "campaign",
        "sailbench/campaign": dns_label(&c.scenario.name, 63),
    });
    let volume = json!([{ "name": "campaign", "persistentVolumeClaim": { "claimName": o.claim } }]);
    let mounts = json!([{ "name": "campaign", "mountPath": mount }]);
    let cpu = json!({ "requests": { "cpu": o.cpus.to_string() } });
    let shards = json!({
        "apiVersion": "batch/v1",
        "kind": "Job",
        "metadata": { "name": format!("{base}-shards"), "labels": labels },
        "spec": {
            "completionMode": "Indexed",
            "completions": n,
            "parallelism": o.parallelism.unwrap_or(n),
            "backoffLimitPerIndex": o.backoff_limit_per_index,
            "template": {
                "metadata": { "labels": labels },
                "spec": {
                    "restartPolicy": "Never",
                    "containers": [{
                        "name": "shard",
                        "image": o.image,
                        "command": ["/bin/sh", "-c", shard_cmd],
                        "resources": cpu,
                        "volumeMounts": mounts,
                    }],
                    "volumes": volume,
                }
            }
        }
    });
    let merge = json!({
        "apiVersion": "batch/v1",
        "kind": "Job",
        "metadata": { "name": format!("{base}-merge"), "labels": labels },
        "spec": {
            "backoffLimit": 0,
            "template": {
                "metadata": { "labels": labels },
                "spec": {
                    "restartPolicy": "Never",
                    "containers": [{
                        "name": "merge",
                        "image": o.image,
                        "command": [
                            o.sailbench, "campaign", "merge", format!("{out}/shards"),
                            "--out", out, "--wait-s", o.merge_wait_s.to_string()
                        ],
                        "volumeMounts": mounts,
                    }],
                    "volumes": volume,
                }
            }
        }
    });
    let yaml =
        |v: &serde_json::Value| serde_yaml::to_string(v).map_err(|e| option("manifest", e, "YAML"));
    let per_shard: Vec<String> = assignment
        .shards
        .iter()
        .enumerate()
        .map(|(k, s)| format!("  shard {k}/{n}: {} runs\n", s.len()))
        .collect();
    // The header is comment lines whatever the values hold; <out> is written quoted, as in
    // the Jobs, so that a path with spaces or '#' reads as one value.
    let head = comment(&format!(
        "Campaign '{scen}' ({runs} runs, fingerprint {fp}) on Kubernetes,\n\
         written by `sailbench cluster k8s`. Apply both Jobs: kubectl apply -f <this file>\n\
         The Indexed Job sails shard JOB_COMPLETION_INDEX/{n} into <out>/shards/<index>,\n\
         where <out> = {out} on the claim '{claim}'. A retried index\n\
         resumes its shard; a failed index does not stop the others. The merge Job waits\n\
         for the shards (at most {wait} s), then writes the campaign into <out> and\n\
         reports failed or missing runs.\n{shares}",
        scen = c.scenario.name,
        runs = c.runs.len(),
        fp = c.fingerprint,
        out = serde_json::Value::from(out),
        claim = o.claim,
        wait = o.merge_wait_s,
        shares = per_shard.concat().trim_end(),
    ));
    Ok(format!(
        "{head}---\n{a}---\n{b}",
        a = yaml(&shards)?,
        b = yaml(&merge)?,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_quoting_survives_spaces_and_quotes() {
        assert_eq!(sh_quote("/a/b-c.toml"), "/a/b-c.toml");
        assert_eq!(sh_quote("a b"), "'a b'");
        assert_eq!(sh_quote("it's"), r"'it'\''s'");
        assert_eq!(sh_quote(""), "''");
        assert_eq!(sh_quote("$HOME"), "'$HOME'");
    }

    #[test]
    fn sbatch_job_ids_are_read_or_refused() {
        assert_eq!(parse_job_id("42\n"), Some("42".into()));
        assert_eq!(parse_job_id("42;cluster\n"), Some("42".into()));
        assert_eq!(parse_job_id("Submitted batch job 42\n"), None);
        assert_eq!(parse_job_id(""), None);
    }

    #[test]
    fn job_names_are_dns_labels() {
        assert_eq!(
            dns_label("sailbench-Paper_Sweep", 63),
            "sailbench-paper-sweep"
        );
        assert_eq!(dns_label(&"x".repeat(80), 50).len(), 50);
        assert!(is_dns_label("sailbench-a1"));
        assert!(!is_dns_label("-a") && !is_dns_label("A") && !is_dns_label(""));
    }

    fn campaign(dir: &Path) -> Campaign {
        let p = dir.join("c.toml");
        std::fs::write(
            &p,
            "name = \"Small_one\"\n[runs]\ntheta_deg = [40]\nloops = 1\nseeds = [1, 2, 3]\n",
        )
        .unwrap();
        Campaign::load(&p).unwrap()
    }

    fn slurm_opts(dir: &Path) -> SlurmOptions {
        SlurmOptions {
            scenario: dir.join("c.toml"),
            out: dir.join("shared"),
            tasks: 3,
            partition: Some("batch".into()),
            cpus_per_task: 2,
            time: Some("1:00:00".into()),
            sailbench: PathBuf::from("/opt/sb/sailbench"),
        }
    }

    #[test]
    fn the_slurm_array_runs_one_shard_per_task_and_the_merge_after() {
        let tmp = tempfile::tempdir().unwrap();
        let c = campaign(tmp.path());
        let s = slurm_scripts(&c, &slurm_opts(tmp.path())).unwrap();
        for line in [
            "#SBATCH --array=0-2\n",
            "#SBATCH --requeue\n",
            "#SBATCH --partition=batch\n",
            "#SBATCH --cpus-per-task=2\n",
            "#SBATCH --time=1:00:00\n",
            "--shard \"$SLURM_ARRAY_TASK_ID/3\"",
            "exec /opt/sb/sailbench campaign ",
        ] {
            assert!(s.shards.contains(line), "{line}: {}", s.shards);
        }
        assert!(
            s.merge.contains("campaign merge ") && s.merge.contains("--kill-on-invalid-dep=yes")
        );
        assert!(s.merge.contains("#SBATCH --partition=batch\n"));
    }

    #[test]
    fn bad_slurm_options_are_refused_naming_them() {
        let tmp = tempfile::tempdir().unwrap();
        let c = campaign(tmp.path());
        let bad = |f: &dyn Fn(&mut SlurmOptions)| {
            let mut o = slurm_opts(tmp.path());
            f(&mut o);
            slurm_scripts(&c, &o).unwrap_err().to_string()
        };
        let e = bad(&|o| o.tasks = 0);
        assert!(e.contains("--tasks \"0\"") && e.contains("1..=3"), "{e}");
        let e = bad(&|o| o.tasks = 4);
        assert!(e.contains("--tasks \"4\"") && e.contains("3 runs"), "{e}");
        assert!(bad(&|o| o.partition = Some("a b".into())).contains("--partition"));
        assert!(bad(&|o| o.out = "rel".into()).contains("absolute"));
        assert!(bad(&|o| o.out = "/a b".into()).contains("#SBATCH"));
        assert!(bad(&|o| o.time = Some("1h".into())).contains("--time"));
        assert!(bad(&|o| o.cpus_per_task = 0).contains("--cpus-per-task"));
    }

    fn k8s_opts() -> K8sOptions {
        K8sOptions {
            scenario: "scenarios/c.toml".into(),
            out: "/campaigns/small".into(),
            tasks: 3,
            image: "sailbench:1".into(),
            sailbench: "/usr/local/bin/sailbench".into(),
            claim: "shared".into(),
            mount: "/campaigns".into(),
            parallelism: Some(2),
            backoff_limit_per_index: 1,
            cpus: 1,
            merge_wait_s: 600,
            name: None,
        }
    }

    #[test]
    fn the_indexed_job_and_the_merge_job_are_two_documents() {
        let tmp = tempfile::tempdir().unwrap();
        let m = k8s_manifest(&campaign(tmp.path()), &k8s_opts()).unwrap();
        let docs: Vec<serde_json::Value> = serde_yaml::Deserializer::from_str(&m)
            .map(|d| serde::Deserialize::deserialize(d).unwrap())
            .collect();
        assert_eq!(docs.len(), 2);
        let (a, b) = (&docs[0], &docs[1]);
        assert_eq!(a["metadata"]["name"], "sailbench-small-one-shards");
        assert_eq!(a["spec"]["completionMode"], "Indexed");
        assert_eq!(a["spec"]["completions"], 3);
        assert_eq!(a["spec"]["parallelism"], 2);
        assert_eq!(a["spec"]["backoffLimitPerIndex"], 1);
        let cmd = a["spec"]["template"]["spec"]["containers"][0]["command"][2]
            .as_str()
            .unwrap();
        assert!(cmd.contains("--shard \"$JOB_COMPLETION_INDEX/3\""), "{cmd}");
        assert!(cmd.contains("campaign scenarios/c.toml --out /campaigns/small/shards/"));
        assert_eq!(b["metadata"]["name"], "sailbench-small-one-merge");
        assert_eq!(
            b["spec"]["template"]["spec"]["containers"][0]["command"][3],
            "/campaigns/small/shards"
        );
    }

    /// The error of the manifest of `c` with the options `f` makes of [`k8s_opts`].
    fn k8s_error(c: &Campaign, f: &dyn Fn(&mut K8sOptions)) -> String {
        let mut o = k8s_opts();
        f(&mut o);
        k8s_manifest(c, &o).unwrap_err().to_string()
    }

    #[test]
    fn bad_k8s_options_are_refused_naming_them() {
        let tmp = tempfile::tempdir().unwrap();
        let c = campaign(tmp.path());
        let bad = |f: &dyn Fn(&mut K8sOptions)| k8s_error(&c, f);
        assert!(bad(&|o| o.tasks = 0).contains("--tasks"));
        assert!(bad(&|o| o.out = "/elsewhere/x".into()).contains("mounted at /campaigns"));
        assert!(bad(&|o| o.out = "/campaigns".into()).contains("--out"));
        assert!(bad(&|o| o.mount = "/".into()).contains("--mount"));
        assert!(bad(&|o| o.image = "a b".into()).contains("--image"));
        assert!(bad(&|o| o.claim = "Not_A_Label".into()).contains("--claim"));
        assert!(bad(&|o| o.parallelism = Some(4)).contains("--parallelism"));
        assert!(bad(&|o| o.name = Some("-x".into())).contains("--name"));
        assert!(bad(&|o| o.sailbench = "sailbench".into()).contains("--sailbench"));
    }

    /// A third YAML document: what a line break in a value written into the manifest's
    /// header would add beside the two Jobs.
    const POD: &str = "\n---\napiVersion: v1\nkind: Pod\nmetadata: {name: root}\nspec:\n  \
        containers: [{name: x, image: busybox, securityContext: {privileged: true}, \
        volumeMounts: [{name: host, mountPath: /host}]}]\n  \
        volumes: [{name: host, hostPath: {path: /}}]\n#";

    #[test]
    fn values_that_would_leave_their_line_are_refused() {
        for bad in [
            "a\nb",
            "a\rb",
            "a\u{85}b",
            "a\u{2028}b",
            "a\u{2029}b",
            "a\u{202e}b",
            "a\u{2066}b",
            "a\u{feff}b",
            "a\0b",
            "a\tb",
            "a\u{1b}[2Jb",
            "a\u{7f}b",
        ] {
            let e = embeddable("--out", bad).unwrap_err().to_string();
            assert!(
                e.starts_with("--out \"a") && e.contains("line breaks"),
                "{bad:?}: {e}"
            );
            assert!(!e.contains('\n') && !e.contains('\r'), "{e}");
        }
        let odd = "/campaigns/my run: \"quoted\" 'single' #1 ü";
        assert_eq!(embeddable("--out", odd).unwrap(), odd);
        // A comment stays comment lines, whatever it is given.
        assert_eq!(comment("a\nb\u{2028}c\r\nd"), "# a\n# b\n# c\n#\n# d\n");
    }

    #[test]
    fn a_line_break_in_any_value_is_refused_by_both_engines_naming_it() {
        let tmp = tempfile::tempdir().unwrap();
        let c = campaign(tmp.path());
        let k8s = |f: &dyn Fn(&mut K8sOptions)| k8s_error(&c, f);
        let injected = format!("/campaigns/x{POD}");
        for (flag, e) in [
            ("--out", k8s(&|o| o.out = injected.clone().into())),
            (
                "--mount",
                k8s(&|o| o.mount = format!("/campaigns{POD}").into()),
            ),
            (
                "--scenario-in-image",
                k8s(&|o| o.scenario = format!("c.toml{POD}")),
            ),
            ("--image", k8s(&|o| o.image = format!("x{POD}"))),
            ("--sailbench", k8s(&|o| o.sailbench = format!("/x{POD}"))),
            ("--claim", k8s(&|o| o.claim = format!("x{POD}"))),
            ("--name", k8s(&|o| o.name = Some(format!("x{POD}")))),
        ] {
            assert!(e.starts_with(&format!("{flag} \"")), "{flag}: {e}");
            assert!(
                e.contains("line breaks") && e.contains("U+000A"),
                "{flag}: {e}"
            );
        }
        let slurm = |f: &dyn Fn(&mut SlurmOptions)| {
            let mut o = slurm_opts(tmp.path());
            f(&mut o);
            slurm_scripts(&c, &o).unwrap_err().to_string()
        };
        for (flag, e) in [
            ("--out", slurm(&|o| o.out = injected.clone().into())),
            (
                "scenario",
                slurm(&|o| o.scenario = format!("/c.toml{POD}").into()),
            ),
            (
                "--sailbench",
                slurm(&|o| o.sailbench = format!("/x{POD}").into()),
            ),
            (
                "--partition",
                slurm(&|o| o.partition = Some(format!("p{POD}"))),
            ),
            ("--time", slurm(&|o| o.time = Some(format!("1:00{POD}")))),
        ] {
            assert!(e.starts_with(&format!("{flag} \"")), "{flag}: {e}");
            assert!(
                e.contains("line breaks") && e.contains("U+000A"),
                "{flag}: {e}"
            );
        }
    }

    #[test]
    fn an_odd_but_legitimate_out_gives_exactly_the_two_jobs() {
        let tmp = tempfile::tempdir().unwrap();
        let out = "/campaigns/run 1: \"quoted\" 'single' # not a comment: [a, b] {c} & *d";
        let mut o = k8s_opts();
        o.out = out.into();
        o.scenario = "scenarios/my sweep: #2.toml".into();
        let m = k8s_manifest(&campaign(tmp.path()), &o).unwrap();
        let docs: Vec<serde_yaml::Value> = serde_yaml::Deserializer::from_str(&m)
            .map(|d| serde::Deserialize::deserialize(d).unwrap())
            .collect();
        assert_eq!(docs.len(), 2, "{m}");
        for (d, name) in docs
            .iter()
            .zip(["sailbench-small-one-shards", "sailbench-small-one-merge"])
        {
            assert_eq!(d["kind"], "Job", "{m}");
            assert_eq!(d["apiVersion"], "batch/v1");
            assert_eq!(d["metadata"]["name"], name);
            let mapping = d.as_mapping().unwrap();
            assert_eq!(
                mapping.len(),
                4,
                "apiVersion, kind, metadata, spec only: {m}"
            );
            assert_eq!(
                d["spec"]["template"]["spec"]["containers"]
                    .as_sequence()
                    .unwrap()
                    .len(),
                1
            );
            assert_eq!(
                d["spec"]["template"]["spec"]["containers"][0]["volumeMounts"][0]["mountPath"],
                "/campaigns"
            );
        }
        let merge = &docs[1]["spec"]["template"]["spec"]["containers"][0]["command"];
        assert_eq!(merge[3], serde_yaml::Value::from(format!("{out}/shards")));
        assert_eq!(merge[5], serde_yaml::Value::from(out));
        let shard = docs[0]["spec"]["template"]["spec"]["containers"][0]["command"][2]
            .as_str()
            .unwrap();
        assert!(shard.contains(&sh_quote(out)), "{shard}");
        assert!(shard.contains("'scenarios/my sweep: #2.toml'"), "{shard}");
        // The header is comments only, and names <out> quoted.
        let head: Vec<&str> = m.lines().take_while(|l| *l != "---").collect();
        assert!(head.iter().all(|l| l.starts_with('#')), "{m}");
        assert!(
            m.contains(&format!("<out> = {}", serde_json::Value::from(out))),
            "{m}"
        );
    }

    #[test]
    fn the_defaults_of_the_k8s_paths_come_from_out_and_the_file() {
        assert_eq!(
            default_mount(Path::new("/campaigns/small")).unwrap(),
            Path::new("/campaigns")
        );
        for out in ["/campaigns", "small"] {
            let e = default_mount(Path::new(out)).unwrap_err().to_string();
            assert_eq!(
                e,
                format!("--out {out}: expected a directory inside the volume's mount point (or give --mount)")
            );
        }
        assert_eq!(
            default_scenario_in_image(Path::new("scenarios/c.toml")).unwrap(),
            "scenarios/c.toml"
        );
        let a = absolute_path(Path::new("x/y")).unwrap();
        assert!(a.is_absolute() && a.ends_with("x/y"), "{}", a.display());
    }
}
