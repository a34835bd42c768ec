//! `hand_orientation`: the project's command-line tool.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod bench;
mod bench_check;
mod bench_detector;
mod confidence;
mod doctor;
mod eval;
mod eval_detector;
mod eval_report;
mod eval_sensors;
mod evaluation;
mod fuzz;
mod plot;
mod replay;
mod sim_bag;
mod stats;
mod synth;
mod synth_report;
mod tail;
mod train;
mod train_detector;

/// This checkout (the bags, scripts and models the binary was built with).
/// This run's command line as a record keeps it: the program as `hand_orientation` (not the
/// path it ran from) and the arguments as given.
pub fn command_line() -> String {
    std::iter::once("hand_orientation".to_string())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ")
}

pub fn repo_root() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[derive(Debug, Parser)]
#[command(
    name = "hand_orientation",
    version,
    about = "Hand orientation from depth images"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Check the installation: libtorch and its BLAS (measured), ROS, the hand mesh, the core.
    Doctor(doctor::Args),
    /// Render synthetic depth frames of hands with exact labels and a preview sheet.
    Synth(synth::Args),
    /// Statistics, sample pictures and speed of the synthetic data (Markdown + PNG).
    SynthReport(synth_report::Args),
    /// Train one stage network on on-the-fly synthetic samples (checkpoints, --resume).
    Train(train::Args),
    /// Train the whole-frame hand detector on synthetic frames of every sensor profile.
    TrainDetector(train_detector::Args),
    /// Evaluate the models on held-out synthetic data: JSON, Markdown report, plots.
    Eval(eval::Args),
    /// The default pipeline end to end on held-out scenes of every depth-camera profile, per
    /// distance bin (JSON, Markdown table).
    EvalSensors(eval_sensors::Args),
    /// The hand detector on held-out frames of every profile: recall, precision, side, the
    /// orientation from detected hands, time per frame.
    EvalDetector(eval_detector::Args),
    /// Record the simulated Kinect + openni_tracker world into a bag (with ground truth).
    SimBag(sim_bag::Args),
    /// Replay a bag through the estimator without roscore; accuracy where it has ground truth.
    Replay(replay::Args),
    /// Latency per frame and per stage on recorded frames, against a Python + PyTorch reference.
    Bench(bench::Args),
    /// Seeded random and mutated inputs through every input path: crashes, hangs, outcomes.
    Fuzz(fuzz::Args),
}

fn main() -> Result<()> {
    // idle OpenMP workers sleep instead of spinning on the core another thread needs
    ros_bridge::openmp::restart_with_passive_openmp()
        .map_err(|e| anyhow::anyhow!("restarting with OMP_WAIT_POLICY=PASSIVE: {e}"))?;
    match Cli::parse().command {
        Command::Doctor(args) => doctor::run(&args),
        Command::Synth(args) => synth::run(&args),
        Command::SynthReport(args) => synth_report::run(&args),
        Command::Train(args) => train::run(&args),
        Command::TrainDetector(args) => train_detector::run(&args),
        Command::Eval(args) => {
            let figures = eval::run(&args)?;
            if let Some(report) = &args.report {
                let md = eval_report::markdown(&figures, &args.regenerate_command());
                std::fs::write(report, md)
                    .map_err(|e| anyhow::anyhow!("writing {}: {e}", report.display()))?;
                println!("report: {}", report.display());
            }
            println!("{}", eval_report::headline(&figures));
            Ok(())
        }
        Command::EvalSensors(args) => eval_sensors::run(&args).map(|_| ()),
        Command::EvalDetector(args) => eval_detector::run(&args).map(|_| ()),
        Command::SimBag(args) => sim_bag::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::Fuzz(args) => fuzz::run(&args),
    }
}
