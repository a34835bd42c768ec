//! `hand_orientation`: the project's command-line tool.

use anyhow::Result;
use clap::{Parser, Subcommand};

mod doctor;
mod draw;
mod synth;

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
}

fn main() -> Result<()> {
    match Cli::parse().command {
        Command::Doctor(args) => doctor::run(&args),
        Command::Synth(args) => synth::run(&args),
    }
}
