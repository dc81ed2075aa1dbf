//! `sailbench`: the operator's command for the Hybrid Sailboat-II hardware-in-the-loop bench.

use clap::{Parser, Subcommand};

mod cli;

#[derive(Parser, Debug)]
#[command(
    name = "sailbench",
    version,
    about = "Hardware-in-the-loop test bench for the Hybrid Sailboat-II"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Sail the paper's course fully emulated and print energy per theta.
    Sail(cli::sail::SailArgs),
    /// Generate the forward-force map (paper eq. 3-4) from the physics parameters.
    Forcemap(cli::sail::ForceMapArgs),
    /// Run the scripted six-service demo exchange under the lockstep clock.
    Demo(cli::demo::DemoArgs),
    /// Run one service alone as a lockstep participant (what each process of a rig runs).
    Node(cli::demo::NodeArgs),
    /// Run the lockstep or real-time clock for services in other processes.
    Clock(cli::demo::ClockArgs),
    /// Publish the real STAr PC's position datagrams (UDP) as star/fix.
    StarLink(cli::star_link::StarLinkArgs),
    /// A link with faults (delay, rate, drop, reorder, stall, cut) between a PC and a Pi.
    LinkProxy(cli::link_proxy::LinkProxyArgs),
    /// Forward topics between the local iceoryx2 bus and zenoh, both directions.
    Bridge(cli::bridge::BridgeArgs),
    /// List live services with their last-seen age.
    Nodes(cli::inspect::NodesArgs),
    /// List topics with publishers, subscribers and measured rate.
    Topics(cli::inspect::TopicsArgs),
    /// Print the messages of one topic, one per line.
    Echo(cli::inspect::EchoArgs),
    /// Print the bus schema: topics, message fields and the byte format.
    Schema(cli::schema::SchemaArgs),
    /// Benchmarks (ratios against a baseline measured in the same run).
    Bench(cli::bench::BenchArgs),
    /// Check a scenario file, or print the scenario JSON schema.
    Scenario(cli::campaign::ScenarioArgs),
    /// Run every run of a scenario file fully emulated, in parallel, resumably (or one
    /// shard of them); merge shards; show their status.
    Campaign(cli::campaign::CampaignArgs),
    /// A campaign's shards on a cluster: a Slurm job array or a Kubernetes Indexed Job.
    Cluster(cli::cluster::ClusterArgs),
    /// The paper's Table I and figures from a campaign directory.
    Report(cli::campaign::ReportArgs),
    /// Search theta (and the motor duty) for the lowest energy per loop with few runs,
    /// through the campaign's runs (any rig, resumable).
    Optimize(cli::optimize::OptimizeArgs),
    /// Fit the electrical model (and named boat parameters) to a measured table or run.
    Calibrate(cli::calibrate::CalibrateArgs),
    /// Every parameter's unit, source and plausible range (docs/parameters.md), or a check.
    Params(cli::params::ParamsArgs),
    /// How the energies and the cheapest angle move with the course bars and the wind.
    Sensitivity(cli::sensitivity::SensitivityArgs),
    /// Draw named values inside their plausible ranges and sail the sweep for each draw,
    /// resumably; `explore summarize` tabulates the draws.
    Explore(cli::explore::ExploreArgs),
    /// The boat's steady speed, VMG and leeway at each heading off the wind.
    Polar(cli::polar::PolarArgs),
    /// Check, recover and export MCAP recordings of runs.
    Log(cli::log::LogArgs),
    /// Publish a recording back onto the bus (real time, n x, or lockstep).
    Replay(cli::replay::ReplayArgs),
    /// Rigs: start, supervise and stop one side of a rig; check rig files.
    Rig(cli::rig::RigCmdArgs),
    /// Make a CA and the TLS certificates of the PC, the Pi and the router.
    Certs(cli::certs::CertsArgs),
    /// Publish one message (JSON) on a topic, e.g. to poke a command by hand.
    Put(cli::put::PutArgs),
}

fn main() -> std::process::ExitCode {
    // Before any thread starts: zenoh reads its runtime threads from the environment.
    sailbench_bus::prefer_one_zenoh_thread();
    let filter = tracing_subscriber::EnvFilter::try_from_env("SAILBENCH_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    {
        use tracing_subscriber::layer::SubscriberExt as _;
        use tracing_subscriber::util::SubscriberInitExt as _;
        use tracing_subscriber::Layer as _;
        let acl = tracing_subscriber::filter::Targets::new()
            .with_target(cli::acl_watch::ACL_TARGET, tracing::Level::TRACE);
        tracing_subscriber::registry()
            .with(
                tracing_subscriber::fmt::layer()
                    .with_writer(std::io::stderr)
                    .with_filter(filter),
            )
            .with(cli::acl_watch::AclWatch.with_filter(acl))
            .init();
    }
    // `sailbench … | head -1`: when the reader of standard output (or error) goes away, the
    // command ends quietly with status 141, what a shell shows for a tool ended by SIGPIPE.
    // `sailbench … > /dev/full` (a full disk): it ends with one line naming the stream and
    // the system's reason, and status 74 (EX_IOERR), instead of a panic's 101.
    //
    // Why not reset SIGPIPE to its default, as many Unix tools do: this process also runs
    // zenoh links over TCP and TLS, and a vectored socket write (`writev`, which rustls
    // uses) carries no MSG_NOSIGNAL, so a peer hanging up would kill the bench with SIGPIPE
    // instead of being an error it reports; and a death by signal skips the unwinding that
    // stops a supervisor's children. So SIGPIPE stays ignored (Rust's default), a write to
    // the closed pipe fails with EPIPE, and the panic `print!` raises for a failed write is
    // told from every other panic here: it prints nothing and unwinds like any panic
    // (children are stopped on the way, files already written stay) to the exit status
    // below. Other panics print as before.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if print_failure(info.payload()).is_none() {
            default_hook(info);
        }
    }));
    match std::panic::catch_unwind(run) {
        Ok(code) => code,
        Err(p) => match print_failure(&*p) {
            Some(PrintFailure::BrokenPipe) => std::process::ExitCode::from(BROKEN_PIPE_EXIT),
            Some(PrintFailure::Other(what)) => {
                use std::io::Write as _;
                // Standard error may be the stream that failed: then there is no one to tell.
                let _ = writeln!(std::io::stderr(), "sailbench: error: {what}");
                std::process::ExitCode::from(IO_ERROR_EXIT)
            }
            None => std::panic::resume_unwind(p),
        },
    }
}

/// Exit status of a command whose output pipe was closed under it: 128 + SIGPIPE.
const BROKEN_PIPE_EXIT: u8 = 141;

/// Exit status of a command that could not write its output (sysexits.h's EX_IOERR).
const IO_ERROR_EXIT: u8 = 74;

/// A panic `print!` or `eprint!` raised because its write failed.
#[derive(Debug, PartialEq)]
enum PrintFailure {
    /// The pipe has no reader: "failed printing to stdout: Broken pipe (os error 32)".
    BrokenPipe,
    /// Any other failed write (a full disk, an I/O error), with the stream and the reason.
    Other(String),
}

/// Whether a panic is a failed `print!`/`eprint!` ("failed printing to stdout: …"), and which.
fn print_failure(payload: &(dyn std::any::Any + Send)) -> Option<PrintFailure> {
    let text = match payload.downcast_ref::<String>() {
        Some(s) => s.as_str(),
        None => payload.downcast_ref::<&str>().copied().unwrap_or(""),
    };
    let rest = text.strip_prefix("failed printing to ")?;
    let (stream, reason) = rest.split_once(": ")?;
    let stream = match stream {
        "stdout" => "standard output",
        "stderr" => "standard error",
        _ => return None,
    };
    let epipe = std::io::Error::from_raw_os_error(libc::EPIPE).to_string();
    Some(if reason == epipe {
        PrintFailure::BrokenPipe
    } else {
        PrintFailure::Other(format!("cannot write to {stream}: {reason}"))
    })
}

/// Parses the command line and runs the command.
fn run() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sail(a) => cli::sail::sail_cmd(a),
        Command::Forcemap(a) => cli::sail::forcemap(a),
        Command::Demo(a) => cli::demo::demo(a),
        Command::Node(a) => cli::demo::node(a),
        Command::Clock(a) => cli::demo::clock(a),
        Command::StarLink(a) => cli::star_link::star_link(a),
        Command::LinkProxy(a) => cli::link_proxy::link_proxy(a),
        Command::Bridge(a) => cli::bridge::bridge(a),
        Command::Nodes(a) => cli::inspect::nodes(a),
        Command::Topics(a) => cli::inspect::topics(a),
        Command::Echo(a) => cli::inspect::echo(a),
        Command::Schema(a) => cli::schema::schema(a),
        Command::Bench(a) => cli::bench::bench(a),
        Command::Scenario(a) => cli::campaign::scenario(a),
        Command::Campaign(a) => cli::campaign::campaign_cmd(a),
        Command::Cluster(a) => cli::cluster::cluster(a),
        Command::Report(a) => cli::campaign::report_cmd(a),
        Command::Optimize(a) => cli::optimize::optimize_cmd(a),
        Command::Calibrate(a) => cli::calibrate::calibrate_cmd(a),
        Command::Params(a) => cli::params::params(a),
        Command::Sensitivity(a) => cli::sensitivity::sensitivity_cmd(a),
        Command::Explore(a) => cli::explore::explore_cmd(a),
        Command::Polar(a) => cli::polar::polar_cmd(a),
        Command::Log(a) => cli::log::log(a),
        Command::Replay(a) => cli::replay::replay(a),
        Command::Rig(a) => cli::rig::rig(a),
        Command::Certs(a) => cli::certs::certs(a),
        Command::Put(a) => cli::put::put(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sailbench: error: {}", error_text(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes, joined by ": ", leaving out a cause whose text the message
/// already carries (many of the bench's error types print their source themselves).
fn error_text(e: &anyhow::Error) -> String {
    let mut text = String::new();
    for cause in e.chain() {
        let c = cause.to_string();
        if text.contains(&c) {
            continue;
        }
        if !text.is_empty() {
            text.push_str(": ");
        }
        text.push_str(&c);
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    fn payload(s: &str) -> Box<dyn std::any::Any + Send> {
        Box::new(s.to_string())
    }

    #[test]
    fn a_failed_print_is_told_by_its_reason() {
        let epipe = std::io::Error::from_raw_os_error(libc::EPIPE);
        let enospc = std::io::Error::from_raw_os_error(libc::ENOSPC);
        assert_eq!(
            print_failure(&*payload(&format!("failed printing to stdout: {epipe}"))),
            Some(PrintFailure::BrokenPipe)
        );
        assert_eq!(
            print_failure(&*payload(&format!("failed printing to stdout: {enospc}"))),
            Some(PrintFailure::Other(format!(
                "cannot write to standard output: {enospc}"
            )))
        );
        assert_eq!(print_failure(&*payload("index out of bounds")), None);
        assert_eq!(
            print_failure(&*payload("failed printing to a file: x")),
            None
        );
    }
}
