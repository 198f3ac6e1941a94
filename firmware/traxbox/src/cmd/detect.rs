//! `traxbox detect` (under construction).

/// Arguments of `traxbox detect`.
#[derive(clap::Args)]
pub struct DetectArgs {}

/// Runs `traxbox detect`.
pub fn main(_args: DetectArgs) -> anyhow::Result<()> {
    anyhow::bail!("traxbox detect is not built yet")
}
