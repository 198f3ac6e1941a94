//! `traxbox run` (under construction).

/// Arguments of `traxbox run`.
#[derive(clap::Args)]
pub struct RunArgs {}

/// Runs `traxbox run`.
pub fn main(_args: RunArgs) -> anyhow::Result<()> {
    anyhow::bail!("traxbox run is not built yet")
}
