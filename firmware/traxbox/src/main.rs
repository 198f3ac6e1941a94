//! `traxbox`: the camera box daemon and its tools.

mod cmd;

use clap::{Parser, Subcommand};

/// The traxbox camera box: tracks trax9 tags and streams their poses to the game PC.
#[derive(Parser)]
#[command(name = "traxbox", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The virtual camera: render simulated frames with ground truth.
    Sim(cmd::sim::SimCmd),
    /// The trax9 dictionary: list codes, render tags, print sheets.
    Tags(cmd::tags::TagsCmd),
    /// Detect tags in image files and print them as JSON.
    Detect(cmd::detect::DetectArgs),
    /// Calibrate the camera from views of the calibration sheet; writes a camera profile.
    Calibrate(cmd::calibrate::CalibrateArgs),
    /// Run the box: capture, track and stream packets.
    Run(cmd::run::RunArgs),
    /// Check cameras, serial port and profile, and say what to fix.
    Doctor(cmd::doctor::DoctorArgs),
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Sim(c) => cmd::sim::main(c),
        Command::Tags(c) => cmd::tags::main(c),
        Command::Detect(c) => cmd::detect::main(c),
        Command::Calibrate(c) => cmd::calibrate::main(c),
        Command::Run(c) => cmd::run::main(c),
        Command::Doctor(c) => cmd::doctor::main(c),
    };
    if let Err(e) = result {
        eprintln!("traxbox: error: {e:#}");
        std::process::exit(1);
    }
}
