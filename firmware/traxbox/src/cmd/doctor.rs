//! `traxbox doctor` (under construction).

/// Arguments of `traxbox doctor`.
#[derive(clap::Args)]
pub struct DoctorArgs {}

/// Runs `traxbox doctor`.
pub fn main(_args: DoctorArgs) -> anyhow::Result<()> {
    anyhow::bail!("traxbox doctor is not built yet")
}
