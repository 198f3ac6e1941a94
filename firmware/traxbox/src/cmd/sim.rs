//! `traxbox sim` (under construction).

/// Arguments of `traxbox sim`.
#[derive(clap::Args)]
pub struct SimCmd {}

/// Runs `traxbox sim`.
pub fn main(_args: SimCmd) -> anyhow::Result<()> {
    anyhow::bail!("traxbox sim is not built yet")
}
