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
    //
    // Why not reset SIGPIPE to its default, as many Unix tools do: this process also runs
    // zenoh links over TCP and TLS, and a vectored socket write (`writev`, which rustls
    // uses) carries no MSG_NOSIGNAL, so a peer hanging up would kill the bench with SIGPIPE
    // instead of being an error it reports; and a death by signal skips the unwinding that
    // stops a supervisor's children. So SIGPIPE stays ignored (Rust's default), a write to
    // the closed pipe fails with EPIPE, and the panic `print!` raises for it is told from
    // every other panic here: it prints nothing and unwinds like any panic (children are
    // stopped on the way) to the exit status below. Other panics print as before.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !broken_pipe_panic(info.payload()) {
            default_hook(info);
        }
    }));
    match std::panic::catch_unwind(run) {
        Ok(code) => code,
        Err(p) if broken_pipe_panic(&*p) => std::process::ExitCode::from(BROKEN_PIPE_EXIT),
        Err(p) => std::panic::resume_unwind(p),
    }
}

/// Exit status of a command whose output pipe was closed under it: 128 + SIGPIPE.
const BROKEN_PIPE_EXIT: u8 = 141;

/// Whether a panic is the one `print!` and `eprint!` raise when their pipe has no reader:
/// "failed printing to stdout: Broken pipe (os error 32)".
fn broken_pipe_panic(payload: &(dyn std::any::Any + Send)) -> bool {
    let text = match payload.downcast_ref::<String>() {
        Some(s) => s.as_str(),
        None => payload.downcast_ref::<&str>().copied().unwrap_or(""),
    };
    let epipe = std::io::Error::from_raw_os_error(libc::EPIPE).to_string();
    text.starts_with("failed printing to std") && text.ends_with(&epipe)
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
