//! `hand_orientation`: the project's command-line tool.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod doctor;
mod draw;
mod synth;
mod synth_report;
mod train;
mod eval;
mod eval_report;
mod plot;

#[derive(Debug, Parser)]
#[command(name = "hand_orientation", version, about = "Hand orientation from depth images")]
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
    /// Evaluate the models on held-out synthetic data: JSON, Markdown report, plots.
    Eval(eval::Args),
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Doctor(args) => doctor::run(&args),
        Command::Synth(args) => synth::run(&args),
        Command::SynthReport(args) => synth_report::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Eval(args) => eval::run(&args),
    }
}
