//! `traxbox tags` (under construction).

/// Arguments of `traxbox tags`.
#[derive(clap::Args)]
pub struct TagsCmd {}

/// Runs `traxbox tags`.
pub fn main(_args: TagsCmd) -> anyhow::Result<()> {
    anyhow::bail!("traxbox tags is not built yet")
}
