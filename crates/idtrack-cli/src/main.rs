//! `idtrack`: know who is around the robot and follow one person.
//!
//! Each subcommand lives in its own module; this file only wires them up.

mod args;
mod bench;
mod bench_node;
mod config;
mod diagnose;
mod eval;
mod experiments;
mod export;
mod face;
#[cfg(feature = "face")]
mod identify;
mod node;
mod output;
mod progress;
mod sim;
mod sim_ros2;
mod track;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "idtrack",
    version,
    about = "Identity-specific person tracking and following for mobile robots"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a simulated scenario and record its sensor data and ground truth.
    Sim(sim::SimArgs),
    /// Benchmarks that print a table (`idtrack bench sim|face|render`).
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// Leg classifier: train and inspect.
    #[command(subcommand)]
    Legs(track::LegsCommand),
    /// Run the anonymous person tracker over a ROS1 bag or MCAP file.
    TrackBag(track::TrackBagArgs),
    /// Score laser-only, depth-only and fused tracking on simulated scenarios (CLEAR-MOT).
    TrackSim(track::TrackSimArgs),
    /// Face model files: install and list.
    #[command(subcommand)]
    Models(face::ModelsCommand),
    /// Face recognition: enrol, forget, identify, choose the threshold.
    #[command(subcommand)]
    Face(face::FaceCommand),
    /// Score tracker output against ground truth (CLEAR-MOT, identity metrics).
    Eval(eval::EvalArgs),
    /// A recorded run as a ROS1 bag and/or a rosbag2 MCAP file (`/scan`, `/odom`, `/tf`, ...).
    Export(export::ExportArgs),
    /// Reproduce the paper's five experiments with every method.
    Experiments(experiments::ExperimentsArgs),
    /// The tables, checks and charts of an `experiments` run, made again from its results.json.
    Report(experiments::ReportArgs),
    /// Why a run went as it did (`idtrack diagnose trace`, `misnames`, `miss-causes`, `soak`, ...).
    #[command(subcommand)]
    Diagnose(diagnose::DiagnoseCommand),
    /// The pipeline's configuration file: print the defaults, or check a file.
    #[command(subcommand)]
    Config(config::ConfigCommand),
    /// The live ROS 2 node: laser scans, odometry and TF in, `people_msgs/People` and
    /// `/diagnostics` out (no ROS install needed).
    Node(node::NodeArgs),
    /// Who is where: tracker, face networks and identity fusion over a recording (MCAP or ROS1 bag).
    #[cfg(feature = "face")]
    Identify(identify::IdentifyArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim(a) => sim::run(a),
        Command::Bench(c) => bench::run(c),
        Command::Legs(c) => track::legs(c),
        Command::TrackBag(a) => track::track_bag(a),
        Command::TrackSim(a) => track::track_sim(a),
        Command::Models(c) => face::models(c),
        Command::Face(c) => face::face(c),
        Command::Eval(a) => eval::run(a),
        Command::Experiments(a) => experiments::run(a),
        Command::Report(a) => experiments::report(a),
        Command::Export(a) => export::run(a),
        Command::Config(c) => config::run(c),
        Command::Diagnose(c) => diagnose::run(c),
        Command::Node(a) => node::run(a),
        #[cfg(feature = "face")]
        Command::Identify(a) => identify::identify(a),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
