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
    /// Run every run of a scenario file fully emulated, in parallel, resumably.
    Campaign(cli::campaign::CampaignArgs),
    /// The paper's Table I and figures from a campaign directory.
    Report(cli::campaign::ReportArgs),
    /// Fit the electrical model (and named boat parameters) to a measured table or run.
    Calibrate(cli::calibrate::CalibrateArgs),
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
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sail(a) => cli::sail::sail_cmd(a),
        Command::Forcemap(a) => cli::sail::forcemap(a),
        Command::Demo(a) => cli::demo::demo(a),
        Command::Node(a) => cli::demo::node(a),
        Command::Clock(a) => cli::demo::clock(a),
        Command::StarLink(a) => cli::star_link::star_link(a),
        Command::Bridge(a) => cli::bridge::bridge(a),
        Command::Nodes(a) => cli::inspect::nodes(a),
        Command::Topics(a) => cli::inspect::topics(a),
        Command::Echo(a) => cli::inspect::echo(a),
        Command::Schema(a) => cli::schema::schema(a),
        Command::Bench(a) => cli::bench::bench(a),
        Command::Scenario(a) => cli::campaign::scenario(a),
        Command::Campaign(a) => cli::campaign::campaign_cmd(a),
        Command::Report(a) => cli::campaign::report_cmd(a),
        Command::Calibrate(a) => cli::calibrate::calibrate_cmd(a),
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
