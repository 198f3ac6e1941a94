//! `traxbox sim` and `traxbox calibrate` in a build without the simulator: the same names and
//! entry points, taking any arguments and failing with the [`NoSim`] that says what to build.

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

/// `traxbox calibrate`: takes the project's sheet layout from trax-sim.
pub mod calibrate {
    use super::{AnyArgs, NoSim};

    /// Arguments of `traxbox calibrate` (not read: this build has no simulator).
    pub type CalibrateArgs = AnyArgs;

    /// Fails with [`NoSim::CALIBRATE`].
    pub fn main(_args: CalibrateArgs) -> anyhow::Result<()> {
        Err(NoSim::CALIBRATE.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stand_ins_fail_with_the_missing_feature() {
        let args = || AnyArgs {
            _args: vec!["render".into(), "-o".into(), "x".into()],
        };
        let e = sim::main(args()).unwrap_err();
        assert_eq!(e.downcast_ref::<NoSim>(), Some(&NoSim::SIM_RENDER));
        let e = calibrate::main(args()).unwrap_err();
        assert_eq!(e.downcast_ref::<NoSim>(), Some(&NoSim::CALIBRATE));
        assert!(e.to_string().contains("--features sim"), "{e}");
    }
}
