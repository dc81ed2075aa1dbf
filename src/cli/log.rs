//! `log check` and `log export`: what a recording holds, its recovery, CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::{Args, Subcommand};
use sailbench_recorder::{export_csv, read_file, write_recording, ExportError, Recording};

/// `sailbench log`.
#[derive(Args, Debug)]
pub struct LogArgs {
    #[command(subcommand)]
    pub command: LogCommand,
}

/// What to do with a recording.
#[derive(Subcommand, Debug)]
pub enum LogCommand {
    /// Channels, message counts per topic, the time span and the metadata (the run's
    /// wall-clock start among it); recovers damaged files.
    Check(CheckArgs),
    /// One topic as CSV (a header of field names, one row per message).
    Export(ExportArgs),
}

/// `sailbench log check`.
#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Write every message that could be read to this clean, complete MCAP file.
    #[arg(long, value_name = "OUT.mcap")]
    pub recover: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// `sailbench log export`.
#[derive(Args, Debug)]
pub struct ExportArgs {
    /// The MCAP recording.
    pub file: PathBuf,
    /// Topic to export, e.g. rudder/cmd.
    #[arg(long)]
    pub topic: String,
    /// Output CSV file; default: standard output.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// `sailbench log`.
pub fn log(a: LogArgs) -> anyhow::Result<()> {
    match a.command {
        LogCommand::Check(c) => check(c),
        LogCommand::Export(e) => export(e),
    }
}

fn secs(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

fn span_text(rec: &Recording) -> String {
    match rec.span_ns() {
        Some((a, b)) => format!("log time {:.3} s to {:.3} s", secs(a), secs(b)),
        None => "no messages".into(),
    }
}

fn check(a: CheckArgs) -> anyhow::Result<()> {
    let rec = read_file(&a.file)?;
    let counts = rec.counts();
    let total = rec.messages.len();
    if a.json {
        let channels: Vec<_> = rec
            .channels
            .values()
            .map(|c| {
                serde_json::json!({
                    "topic": c.topic,
                    "type": c.schema_name,
                    "encoding": c.message_encoding,
                    "messages": counts.get(&c.topic).copied().unwrap_or(0),
                })
            })
            .collect();
        let report = serde_json::json!({
            "file": a.file.display().to_string(),
            "complete": rec.complete,
            "chunks": rec.chunks,
            "bad_chunks": rec.bad_chunks,
            "channels": channels,
            "messages": total,
            "span_ns": rec.span_ns(),
            "damage": rec.damage.as_ref().map(|d| d.reason.clone()),
            "metadata": rec.metadata,
            "wall_clock_start_unix_ns": rec.wall_clock_start_unix_ns(),
            "wall_clock_start": rec.wall_clock_start_unix_ns().map(sailbench_recorder::rfc3339),
        });
        println!("{report}");
    } else {
        println!(
            "{}: {} MCAP, {} chunks, {} channels, {} messages, {}{}",
            a.file.display(),
            if rec.complete {
                "complete"
            } else {
                "incomplete"
            },
            rec.chunks,
            rec.channels.len(),
            total,
            span_text(&rec),
            rec.dt_ns()
                .map_or(String::new(), |d| format!(", step {} ms", d as f64 * 1e-6)),
        );
        for (name, entries) in &rec.metadata {
            let kv: Vec<String> = entries.iter().map(|(k, v)| format!("{k}={v}")).collect();
            println!("  metadata {name}: {}", kv.join(", "));
        }
        match rec.wall_clock_start_unix_ns() {
            Some(t) => println!(
                "  wall-clock start {} (log times are sim time from 0: a message's wall time \
                 is this plus its log time)",
                sailbench_recorder::rfc3339(t)
            ),
            None => println!("  wall-clock start not recorded (log times are sim time from 0)"),
        }
        println!("  {:<20} {:<28} {:>9}", "topic", "type", "messages");
        for c in rec.channels.values() {
            println!(
                "  {:<20} {:<28} {:>9}",
                c.topic,
                c.schema_name,
                counts.get(&c.topic).copied().unwrap_or(0)
            );
        }
    }
    if let Some(out) = &a.recover {
        write_recording(&rec, out)?;
        println!(
            "recovered {} messages up to {} from {} into {}",
            total,
            rec.span_ns()
                .map_or("-".into(), |(_, b)| format!("{:.3} s", secs(b))),
            a.file.display(),
            out.display()
        );
        return Ok(());
    }
    if let Some(d) = &rec.damage {
        bail!(
            "{}: damaged after {} whole chunks: {}; {} messages are readable ({}); \
             write them to a clean file with --recover <out.mcap>",
            a.file.display(),
            d.after_chunks,
            d.reason,
            total,
            span_text(&rec)
        );
    }
    Ok(())
}

fn export(a: ExportArgs) -> anyhow::Result<()> {
    let rec = read_file(&a.file)?;
    if let Some(d) = &rec.damage {
        eprintln!(
            "warning: {}: damaged ({}); exporting what could be read",
            a.file.display(),
            d.reason
        );
    }
    let rows = match &a.out {
        Some(path) => {
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(path)
                    .with_context(|| format!("cannot create {}", path.display()))?,
            );
            let n = export_csv(&rec, &a.topic, &mut f)
                .with_context(|| format!("{}", a.file.display()))?;
            f.flush()
                .with_context(|| format!("cannot write {}", path.display()))?;
            n
        }
        None => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            match export_csv(&rec, &a.topic, &mut lock) {
                // The reader went away (`| head`): not an error of the export.
                Err(ExportError::Io(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => 0,
                r => r.with_context(|| format!("{}", a.file.display()))?,
            }
        }
    };
    if let Some(path) = &a.out {
        eprintln!("wrote {rows} rows of {} to {}", a.topic, path.display());
    }
    Ok(())
}

/// Reads a recording, refusing a damaged one unless `allow_damaged`.
pub fn open(path: &Path, allow_damaged: bool) -> anyhow::Result<Recording> {
    let rec = read_file(path)?;
    if let (Some(d), false) = (&rec.damage, allow_damaged) {
        bail!(
            "{}: damaged ({}); check it with `sailbench log check`, or pass --allow-damaged",
            path.display(),
            d.reason
        );
    }
    Ok(rec)
}
