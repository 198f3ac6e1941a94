//! Prints every message of a raw board -> host stream, one per line (`Debug`), so two streams
//! can be compared: `cargo run -p trax-wire --features std --example dump_stream -- FILE`.
//!
//! Stats messages, whose figures are wall-clock measurements, are printed as `Stats` alone;
//! `--all` prints them in full. Damaged packets are printed as the decoder's error.

use std::process::ExitCode;
use trax_wire::{Decoder, Msg};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let all = args.iter().any(|a| a == "--all");
    let Some(path) = args.iter().find(|a| !a.starts_with("--")) else {
        eprintln!("usage: dump_stream [--all] FILE (a raw stream, e.g. from `traxbox run --sink file:FILE`)");
        return ExitCode::FAILURE;
    };
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("dump_stream: cannot read {path}: {e}");
            return ExitCode::FAILURE;
        }
    };
    let mut decoder = Decoder::default();
    for item in decoder.feed(&bytes) {
        match item {
            Ok(Msg::Stats(_)) if !all => println!("Stats"),
            Ok(m) => println!("{m:?}"),
            Err(e) => println!("error: {e}"),
        }
    }
    if let Some(e) = decoder.finish() {
        println!("error at end of stream: {e}");
    }
    ExitCode::SUCCESS
}
