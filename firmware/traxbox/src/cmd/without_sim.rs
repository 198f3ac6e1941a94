//! `traxbox sim` in a build without the simulator: the same name and entry point, taking any
//! arguments and failing with the [`NoSim`] that says what to build.

use traxbox::feature::NoSim;

/// Any arguments, so the answer is the missing feature, not a complaint about a flag.
#[derive(clap::Args)]
pub struct AnyArgs {
    /// The command's arguments (this build cannot run it).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    _args: Vec<String>,
}

/// `traxbox sim`: renders frames, which needs the simulator.
pub mod sim {
    use super::{AnyArgs, NoSim};

    /// Arguments of `traxbox sim` (not read: this build has no simulator).
    pub type SimCmd = AnyArgs;

    /// Fails with [`NoSim::SIM_RENDER`].
    pub fn main(_args: SimCmd) -> anyhow::Result<()> {
        Err(NoSim::SIM_RENDER.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stand_in_fails_with_the_missing_feature() {
        let args = || AnyArgs {
            _args: vec!["render".into(), "-o".into(), "x".into()],
        };
        let e = sim::main(args()).unwrap_err();
        assert_eq!(e.downcast_ref::<NoSim>(), Some(&NoSim::SIM_RENDER));
        assert!(e.to_string().contains("--features sim"), "{e}");
    }
}
