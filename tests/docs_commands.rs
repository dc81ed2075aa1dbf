//! Every `sailbench …` command of README.md, the guides in docs/, hil-rigs/README.md and
//! scenarios/README.md runs, so a guide cannot drift from the program: a command whose verb
//! or flag no longer parses, or that no longer does what the guide says, fails here.
//!
//! The commands come from the ```sh blocks (a line starting `sailbench` or
//! `target/release/sailbench`, `\` continuations joined, `# comments` dropped). They run in
//! order, from a scratch directory that sees the repository's `scenarios/`, `hil-rigs/`,
//! `services/` and `docs/` through links, so relative paths read as they do from the top
//! level and every output lands in the scratch directory. The test first makes what a
//! reader would have at hand: `run.mcap` (one recorded loop), `cut.mcap` (that file cut
//! short), a small campaign for a `report` of a directory no command of the guide made, and
//! `certs/` (`sailbench certs --out certs`) for a secured rig where the guide made none.
//! Each file runs from a scratch directory of its own.
//!
//! Substitutions, so that the whole list runs in a minute or two on 2 cores and touches
//! nothing outside its own directory, ports and iceoryx2 space:
//! - a shipped scenario given to `campaign`, `optimize`, `calibrate`, `polar`, `sensitivity`,
//!   `cluster` or `rig up --scenario` becomes a small copy of itself (its θ list, wind,
//!   course, boat files and faults; its first two seeds, 1 loop, a 150 s time limit, no
//!   recording), the copy of each file named the same way wherever the guide names it;
//!   `scenario check` reads the real file;
//! - `optimize` sails at most 8 runs per search (`--max-runs 8`); `polar` settles 2 s and
//!   measures 3 s on seed 1; `sensitivity` sails seed 1 of the small copy;
//! - `<pc-lab-address>` is 127.0.0.1; the zenoh port 7447, the STAr link's UDP port and the
//!   live view's port become free ports of this test; `rig up` without `--scenario` sails
//!   one loop (`--loops 1`);
//! - `/shared/…` and `/campaigns/…` are under the scratch directory; `--submit` is dropped
//!   from `cluster slurm` (tests/slurm.rs submits to a real Slurm); `| kubectl …` is dropped;
//! - commands on iceoryx2 (or a process rig) get this test's own `--iox-prefix`/`--iox-root`.
//!
//! What each must do: exit 0 (most); fail with a named reason where the guide says it fails
//! (`EXPECTED_FAILURES`); or, for a command that serves until stopped (`SERVERS`: a rig side
//! waiting for its peer, `echo`, the STAr link, the live view), still be running after a few
//! seconds. A line ending in `&` starts in the background; the next line runs, then the
//! background ones must have ended well or still be serving, and are stopped.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{free_port, repo_path, Guard, IoxSpace, BIN};

/// Files whose ```sh blocks are checked.
fn doc_files() -> Vec<PathBuf> {
    [
        "README.md",
        "docs/ci.md",
        "docs/hil-engineer.md",
        "docs/lab-operator.md",
        "docs/model.md",
        "hil-rigs/README.md",
        "scenarios/README.md",
    ]
    .iter()
    .map(|f| repo_path(f))
    .collect()
}

/// One command line of a guide.
#[derive(Debug, Clone)]
struct DocCommand {
    file: String,
    line: usize,
    text: String,
}

/// The `sailbench` lines of a Markdown text's ```sh blocks.
fn extract(file: &str, text: &str) -> Vec<DocCommand> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending: Option<(usize, String)> = None;
    for (i, raw) in text.lines().enumerate() {
        let t = raw.trim();
        if let Some(info) = t.strip_prefix("```") {
            in_sh = !in_sh && (info == "sh" || info == "bash" || info == "shell");
            pending = None;
            continue;
        }
        if !in_sh {
            continue;
        }
        let (start, joined) = match pending.take() {
            Some((start, mut acc)) => {
                acc.push(' ');
                acc.push_str(t);
                (start, acc)
            }
            None => (i + 1, t.to_string()),
        };
        if let Some(head) = joined.strip_suffix('\\') {
            pending = Some((start, head.trim_end().to_string()));
            continue;
        }
        let line = strip_comment(&joined);
        let line = line.strip_prefix("target/release/").unwrap_or(line);
        if line.starts_with("sailbench ") {
            out.push(DocCommand {
                file: file.to_string(),
                line: start,
                text: line.to_string(),
            });
        }
    }
    out
}

/// The line without a trailing `# comment` (a `#` after whitespace, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut prev_space = true;
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '\'' | '"') => quote = Some(c),
            (Some(q), c) if c == q => quote = None,
            (None, '#') if prev_space => return line[..i].trim_end(),
            _ => {}
        }
        prev_space = c.is_whitespace();
    }
    line.trim_end()
}

/// Shell words: whitespace-separated, single and double quotes kept together and removed.
fn words(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut has = false;
    let mut quote = None;
    for c in line.chars() {
        match (quote, c) {
            (None, '\'' | '"') => {
                quote = Some(c);
                has = true;
            }
            (Some(q), c) if c == q => quote = None,
            (Some(_), c) => cur.push(c),
            (None, c) if c.is_whitespace() => {
                if has {
                    out.push(std::mem::take(&mut cur));
                    has = false;
                }
            }
            (None, c) => {
                cur.push(c);
                has = true;
            }
        }
    }
    if quote.is_some() {
        return Err(format!("unclosed quote in `{line}`"));
    }
    if has {
        out.push(cur);
    }
    Ok(out)
}

/// What a command must do.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Expect {
    /// Exit 0.
    Succeed,
    /// Exit non-zero with a reason (not a usage error, status 2) naming each of these.
    Fail(&'static [&'static str]),
    /// Still be running (or have exited 0) after a few seconds.
    Serve,
}

/// Commands the guides show failing on purpose: the words they start with, and what the
/// error must name.
const EXPECTED_FAILURES: &[(&[&str], &[&str])] = &[
    // The fault that cannot act on the real Pi, named with the rig.
    (
        &[
            "scenario",
            "check",
            "scenarios/faults.toml",
            "--rig",
            "pi-hil",
        ],
        &["pi-hil"],
    ),
    // One shard of eight sailed: the merge names what is missing.
    (&["campaign", "merge"], &["missing"]),
];

/// Commands that serve until they are stopped.
const SERVERS: &[&[&str]] = &[
    &["rig", "up", "pi-hil"],
    &["echo"],
    &["star-link"],
    &["sail", "--live"],
];

fn starts_with(args: &[String], prefix: &[&str]) -> bool {
    // `sail --live`: the verb, then the flag anywhere.
    if prefix.len() == 2 && prefix[1].starts_with("--") {
        return args.first().is_some_and(|a| a == prefix[0]) && args.iter().any(|a| a == prefix[1]);
    }
    args.len() >= prefix.len() && args.iter().zip(prefix).all(|(a, p)| a == p)
}

fn expectation(args: &[String]) -> Expect {
    if let Some((_, needles)) = EXPECTED_FAILURES
        .iter()
        .find(|(prefix, _)| starts_with(args, prefix))
    {
        return Expect::Fail(needles);
    }
    if SERVERS.iter().any(|p| starts_with(args, p)) {
        return Expect::Serve;
    }
    Expect::Succeed
}

/// The scratch directory, its small scenarios, ports and iceoryx2 space.
struct Scratch {
    dir: tempfile::TempDir,
    iox: IoxSpace,
    zenoh_port: u16,
}

/// Verbs that sail the scenario they are given (and get its small copy).
const SAILING: &[&str] = &[
    "campaign",
    "optimize",
    "calibrate",
    "polar",
    "sensitivity",
    "cluster",
    "rig",
];

impl Scratch {
    fn new() -> Self {
        let dir = tempfile::tempdir().expect("tempdir");
        for d in ["scenarios", "hil-rigs", "services", "docs"] {
            std::os::unix::fs::symlink(repo_path(d), dir.path().join(d)).expect("link");
        }
        std::fs::create_dir_all(dir.path().join("small")).expect("small/");
        // The top level has `target/` once the program is built.
        std::fs::create_dir_all(dir.path().join("target")).expect("target/");
        Self {
            dir,
            iox: IoxSpace::new("docs"),
            zenoh_port: free_port(),
        }
    }

    fn path(&self) -> &Path {
        self.dir.path()
    }

    /// The small copy of a shipped scenario file (made once), by its path as the guide
    /// writes it.
    fn small(&self, shipped: &str) -> String {
        let name = shipped.replace('/', "_");
        let copy = self.path().join("small").join(&name);
        if !copy.exists() {
            let src = repo_path(shipped);
            let text =
                std::fs::read_to_string(&src).unwrap_or_else(|e| panic!("{}: {e}", src.display()));
            let mut v: toml::Table = text
                .parse()
                .unwrap_or_else(|e| panic!("{}: {e}", src.display()));
            let base = src.parent().expect("parent").to_path_buf();
            if let Some(toml::Value::Table(boat)) = v.get_mut("boat") {
                for (_, p) in boat.iter_mut() {
                    if let toml::Value::String(s) = p {
                        *s = base.join(&*s).display().to_string();
                    }
                }
            }
            let runs = v
                .get_mut("runs")
                .and_then(|r| r.as_table_mut())
                .expect("[runs]");
            let seeds: Vec<i64> = match (runs.get("seeds"), runs.get("repetitions")) {
                (Some(toml::Value::Array(a)), _) => {
                    a.iter().filter_map(|s| s.as_integer()).take(2).collect()
                }
                (_, Some(r)) => (1..=r.as_integer().unwrap_or(1).min(2)).collect(),
                _ => vec![1],
            };
            runs.remove("repetitions");
            runs.insert("seeds".into(), seeds.into());
            runs.insert("loops".into(), 1.into());
            for (table, key, value) in [
                ("stop", "time_limit_s", toml::Value::from(150.0)),
                ("outputs", "record", false.into()),
            ] {
                v.entry(table)
                    .or_insert_with(|| toml::Table::new().into())
                    .as_table_mut()
                    .unwrap_or_else(|| panic!("[{table}]"))
                    .insert(key.into(), value);
            }
            std::fs::write(&copy, toml::to_string(&v).expect("toml")).expect("write");
        }
        copy.display().to_string()
    }

    /// The command as it runs here, and whether it ends in `&`.
    fn substitute(&self, cmd: &DocCommand) -> (Vec<String>, bool, Option<String>) {
        let at = format!("{}:{}", cmd.file, cmd.line);
        let mut line = cmd.text.clone();
        // `| kubectl apply -f -`: the manifest is checked here, not applied.
        if let Some(i) = line.find(" | ") {
            line.truncate(i);
        }
        let mut background = false;
        if let Some(head) = line.strip_suffix('&') {
            line = head.trim_end().to_string();
            background = true;
        }
        let mut stdout_to = None;
        if let Some(i) = line.find(" > ") {
            stdout_to = Some(line[i + 3..].trim().to_string());
            line.truncate(i);
        }
        let line = line.replace("<pc-lab-address>", "127.0.0.1");
        let mut args = words(&line).unwrap_or_else(|e| panic!("{at}: {e}"));
        assert_eq!(args.remove(0), "sailbench", "{at}");
        let verb = args.first().cloned().unwrap_or_default();
        let sailing = SAILING.contains(&verb.as_str())
            && !(verb == "campaign" && args.get(1).is_some_and(|a| a == "status" || a == "merge"));
        let zenoh_port = self.zenoh_port.to_string();
        for a in args.iter_mut() {
            // A scenario file, not the reference table beside them.
            if sailing
                && a.starts_with("scenarios/")
                && a.ends_with(".toml")
                && !a.starts_with("scenarios/reference/")
            {
                *a = self.small(a);
            }
            for root in ["/shared/", "/campaigns/"] {
                if let Some(rest) = a.strip_prefix(root) {
                    *a = self
                        .path()
                        .join(root.trim_matches('/'))
                        .join(rest)
                        .display()
                        .to_string();
                }
            }
            if a.ends_with(":7447") {
                *a = format!("{}{zenoh_port}", a.trim_end_matches("7447"));
            }
            if a == "127.0.0.1:5005" {
                *a = format!("127.0.0.1:{}", free_port());
            }
        }
        // Outputs stay in the scratch directory, never in the linked repository.
        for w in args.windows(2) {
            if [
                "--out",
                "--record",
                "--manifest",
                "--recover",
                "--out-physics",
            ]
            .contains(&w[0].as_str())
            {
                assert!(
                    !["scenarios/", "hil-rigs/", "services/", "docs/"]
                        .iter()
                        .any(|r| w[1].starts_with(r)),
                    "{at}: `{}` writes into the repository ({} {})",
                    cmd.text,
                    w[0],
                    w[1]
                );
            }
        }
        if let Some(i) = args.iter().position(|a| a == "--live") {
            if args.get(i + 1).is_none_or(|n| n.starts_with("--")) {
                args.insert(i + 1, format!("127.0.0.1:{}", free_port()));
            }
        }
        match verb.as_str() {
            "cluster" => args.retain(|a| a != "--submit"),
            "optimize" => {
                if let Some(i) = args.iter().position(|a| a == "--max-runs") {
                    args[i + 1] = "8".into();
                } else {
                    args.extend(["--max-runs".into(), "8".into()]);
                }
            }
            "polar" => {
                if !args.iter().any(|a| a.ends_with(".toml")) {
                    args.insert(1, self.small("scenarios/paper-theta-sweep.toml"));
                }
                args.extend(
                    ["--settle-s", "2", "--measure-s", "3", "--seeds", "1"].map(String::from),
                );
            }
            "sensitivity" => {
                if !args.iter().any(|a| a.ends_with(".toml")) {
                    args.insert(1, self.small("scenarios/paper-theta-sweep.toml"));
                }
                if let Some(i) = args.iter().position(|a| a == "--seeds") {
                    args[i + 1] = "1".into();
                }
            }
            "report" => {
                let dir = args.get(1).map(|d| self.path().join(d));
                if dir.is_some_and(|d| !d.join("summary.json").exists()) {
                    args[1] = self.small_campaign();
                }
            }
            "rig" if args.get(1).is_some_and(|a| a == "up" || a == "check") => {
                let rig = args.get(2).cloned().unwrap_or_default();
                if rig.starts_with("pi-") {
                    self.certs();
                }
            }
            _ => {}
        }
        match verb.as_str() {
            "rig" if args.get(1).is_some_and(|a| a == "up") => {
                let rig = args.get(2).cloned().unwrap_or_default();
                if rig.starts_with("pi-") && !args.iter().any(|a| a == "--endpoint") {
                    args.extend(["--endpoint".into(), format!("quic/127.0.0.1:{zenoh_port}")]);
                }
                if !args.iter().any(|a| a == "--scenario" || a == "--loops") {
                    args.extend(["--loops".into(), "1".into()]);
                }
            }
            _ => {}
        }
        let on_iceoryx2 = args
            .windows(2)
            .any(|w| w[0] == "--backend" && w[1] == "iceoryx2")
            || args
                .windows(2)
                .any(|w| w[0] == "--rig" && w[1].starts_with("local-processes"))
            || (verb == "rig" && args.get(1).is_some_and(|a| a == "up"));
        if on_iceoryx2 {
            args.extend([
                "--iox-prefix".into(),
                self.iox.prefix.clone(),
                "--iox-root".into(),
                self.iox.root.path().display().to_string(),
            ]);
        }
        (args, background, stdout_to)
    }

    /// A small finished campaign (made once), for a `report` of a directory no command of
    /// the guide made (the real boat's `runs/pi-hil`).
    fn small_campaign(&self) -> String {
        let out = self.path().join("small-campaign");
        if !out.join("summary.json").exists() {
            let sc = self.small("scenarios/paper-theta-sweep.toml");
            let o = run_sailbench(
                self.path(),
                &[
                    "campaign",
                    &sc,
                    "--out",
                    &out.display().to_string(),
                    "--quiet",
                ],
                None,
            );
            assert!(
                o.status.success(),
                "the small campaign: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        }
        out.display().to_string()
    }

    /// The certificates a secured rig reads (`certs/`), for a guide that uses the rig
    /// without making them first.
    fn certs(&self) {
        if self.path().join("certs/ca.pem").exists() {
            return;
        }
        let o = run_sailbench(self.path(), &["certs", "--out", "certs"], None);
        assert!(
            o.status.success(),
            "certs: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }

    /// `run.mcap` (one recorded loop) and `cut.mcap` (it, cut short).
    fn recordings(&self) {
        let run = self.path().join("run.mcap");
        let o = run_sailbench(
            self.path(),
            &[
                "sail",
                "--theta",
                "40",
                "--loops",
                "1",
                "--record",
                &run.display().to_string(),
            ],
            None,
        );
        assert!(
            o.status.success(),
            "run.mcap: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let bytes = std::fs::read(&run).expect("run.mcap");
        std::fs::write(self.path().join("cut.mcap"), &bytes[..bytes.len() * 2 / 3])
            .expect("cut.mcap");
    }
}

const RUN_LIMIT: Duration = Duration::from_secs(180);
const SERVE_FOR: Duration = Duration::from_secs(3);

fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args).current_dir(dir).stdin(Stdio::null());
    c
}

fn run_sailbench(dir: &Path, args: &[&str], stdout_to: Option<&Path>) -> std::process::Output {
    let out = Guard::spawn(command(dir, args)).wait_output(RUN_LIMIT);
    if let Some(p) = stdout_to {
        std::fs::write(p, &out.stdout).expect("redirect");
    }
    out
}

/// Whether a command did what it must; the reason when not.
fn judge(expect: Expect, out: &std::process::Output) -> Result<(), String> {
    let err = String::from_utf8_lossy(&out.stderr);
    match expect {
        Expect::Succeed | Expect::Serve if out.status.success() => Ok(()),
        Expect::Succeed | Expect::Serve => Err(format!("exited with {}:\n{err}", out.status)),
        Expect::Fail(_) if out.status.success() => {
            Err("succeeded where the guide says it fails".into())
        }
        Expect::Fail(_) if out.status.code() == Some(2) => Err(format!(
            "a usage error, not the failure the guide shows:\n{err}"
        )),
        Expect::Fail(needles) => match needles.iter().find(|n| !err.contains(**n)) {
            Some(n) => Err(format!("the error does not name `{n}`:\n{err}")),
            None => Ok(()),
        },
    }
}

/// Runs one command; a server is stopped after `SERVE_FOR`.
fn exercise(
    dir: &Path,
    args: &[String],
    expect: Expect,
    stdout_to: Option<&Path>,
) -> Result<(), String> {
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    if expect != Expect::Serve {
        return judge(expect, &run_sailbench(dir, &argv, stdout_to));
    }
    let mut g = Guard::spawn(command(dir, &argv));
    let start = Instant::now();
    while start.elapsed() < SERVE_FOR {
        let child = g.0.as_mut().expect("child");
        if child.try_wait().expect("try_wait").is_some() {
            return judge(expect, &g.wait_output(RUN_LIMIT));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(()) // still serving: the Guard stops it.
}

/// Runs every command of the guides in order; the failures, each with its place.
fn exercise_all(commands: &[DocCommand]) -> Vec<String> {
    let scratch = Scratch::new();
    scratch.recordings();
    let mut failures = Vec::new();
    let mut background: Vec<(String, Guard)> = Vec::new();
    for cmd in commands {
        let (args, bg, stdout_to) = scratch.substitute(cmd);
        let at = format!("{}:{}: `{}`", cmd.file, cmd.line, cmd.text);
        if bg {
            let argv: Vec<&str> = args.iter().map(String::as_str).collect();
            background.push((at, Guard::spawn(command(scratch.path(), &argv))));
            continue;
        }
        let stdout_to = stdout_to.map(|f| scratch.path().join(f));
        if let Err(why) = exercise(
            scratch.path(),
            &args,
            expectation(&args),
            stdout_to.as_deref(),
        ) {
            failures.push(format!(
                "{at}\n  ran as: sailbench {}\n  {why}",
                args.join(" ")
            ));
        }
        // The background commands of this step: ended well, or still serving.
        for (bat, mut g) in background.drain(..) {
            let child = g.0.as_mut().expect("child");
            let deadline = Instant::now() + SERVE_FOR;
            while Instant::now() < deadline && child.try_wait().ok().flatten().is_none() {
                std::thread::sleep(Duration::from_millis(50));
            }
            if child.try_wait().ok().flatten().is_some() {
                if let Err(why) = judge(Expect::Succeed, &g.wait_output(RUN_LIMIT)) {
                    failures.push(format!("{bat}\n  {why}"));
                }
            }
        }
        if let Some(f) = &stdout_to {
            let text = std::fs::read_to_string(f).unwrap_or_default();
            if f.extension().is_some_and(|e| e == "json")
                && serde_json::from_str::<serde_json::Value>(&text).is_err()
            {
                failures.push(format!("{at}\n  {} is not JSON", f.display()));
            }
        }
    }
    failures
}

#[test]
fn every_command_of_the_readme_and_the_guides_runs() {
    let mut commands = Vec::new();
    for f in doc_files() {
        let text = std::fs::read_to_string(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let name = f
            .strip_prefix(repo_path("."))
            .unwrap_or(&f)
            .display()
            .to_string();
        let found = extract(&name, &text);
        commands.extend(found);
    }
    for guide in [
        "docs/lab-operator.md",
        "docs/hil-engineer.md",
        "docs/ci.md",
        "docs/model.md",
    ] {
        assert!(
            commands.iter().any(|c| c.file == guide),
            "{guide}: missing, or no command found in it"
        );
    }
    // Each file from a scratch directory of its own, as a reader starting on it would.
    let mut failures = Vec::new();
    let mut files: Vec<&str> = commands.iter().map(|c| c.file.as_str()).collect();
    files.dedup();
    for f in files {
        let of_file: Vec<DocCommand> = commands.iter().filter(|c| c.file == f).cloned().collect();
        failures.extend(exercise_all(&of_file));
    }
    assert!(
        failures.is_empty(),
        "{} of {} commands of the guides failed:\n\n{}",
        failures.len(),
        commands.len(),
        failures.join("\n\n")
    );
}

#[test]
fn the_check_fails_a_command_that_no_longer_parses_or_works() {
    let doc = "Text.\n\n```sh\nsailbench campaign scenarios/paper-theta-sweep.toml --out target/x --no-such-flag\n\
               sailbench scenario check scenarios/no-such-file.toml   # a comment\n\
               sailbench report target/x \\\n  --reference scenarios/reference/paper-table1.toml\n```\n\n\
               ```toml\nsailbench = \"not a command\"\n```\n";
    let commands = extract("test.md", doc);
    assert_eq!(commands.len(), 3, "{commands:?}");
    assert_eq!(
        commands[1].text,
        "sailbench scenario check scenarios/no-such-file.toml"
    );
    assert_eq!(
        commands[2].text,
        "sailbench report target/x --reference scenarios/reference/paper-table1.toml"
    );
    assert_eq!((commands[2].line, commands[1].line), (6, 5));
    let failures = exercise_all(&commands[..2]);
    assert_eq!(failures.len(), 2, "{failures:#?}");
    assert!(
        failures[0].contains("unexpected argument '--no-such-flag'"),
        "{}",
        failures[0]
    );
    assert!(
        failures[1].contains("exited with")
            && failures[1].matches("no-such-file.toml").count() >= 3,
        "{}",
        failures[1]
    );
}

#[test]
fn shell_words_keep_quoted_json_together() {
    assert_eq!(
        words(r#"sailbench put motor/cmd '{"left_duty":0.2,"right_duty":0}' --as motor"#).unwrap(),
        [
            "sailbench",
            "put",
            "motor/cmd",
            r#"{"left_duty":0.2,"right_duty":0}"#,
            "--as",
            "motor"
        ]
    );
    assert!(words("sailbench 'open").is_err());
    assert_eq!(
        strip_comment("sailbench x '#not' # yes"),
        "sailbench x '#not'"
    );
}
