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
    #[cfg_attr(
        not(feature = "sim"),
        command(about = "The virtual camera (not in this build: needs the `sim` feature)")
    )]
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

/// Exit status of a process that wrote to a closed pipe (128 + SIGPIPE), as shell tools give.
const BROKEN_PIPE_STATUS: i32 = 141;

/// Output piped into a reader that stops early (`traxbox tags list --json | head`) is not a
/// fault: end quietly, as a tool killed by SIGPIPE would, instead of printing a panic.
fn end_quietly_on_a_closed_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let msg = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if msg.starts_with("failed printing to std") && msg.contains("Broken pipe") {
            std::process::exit(BROKEN_PIPE_STATUS);
        }
        default(info);
    }));
}

fn main() {
    end_quietly_on_a_closed_pipe();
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
