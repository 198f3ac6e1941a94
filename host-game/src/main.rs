//! `trax-game`: Train Trax on the PC (under construction).

fn main() {
    eprintln!("trax-game: not built yet");
    std::process::exit(1);
}
