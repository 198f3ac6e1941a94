//! The optional parts of this build: whether the simulator is in, and the error a source or
//! command that needs it gives when it is not.
//!
//! The simulator and its renderer (trax-sim, the `sim` feature, on by default) make frames
//! and print tags; the board needs neither, so its package is built without them and stays
//! smaller. What needs them then fails with [`NoSim`], which names the feature to build with.

use std::fmt;

/// Whether this build carries the simulator and renderer (the `sim` feature).
pub const SIM: bool = cfg!(feature = "sim");

/// The source to run on when there is no camera: the simulator when this build has it, else
/// a directory of saved frames (for the hints of the camera errors).
pub const NO_CAMERA_SOURCE: &str = if SIM {
    "--source sim"
} else {
    "--source dir:PATH (saved PNG frames)"
};

/// How to calibrate the camera with this build, for the warnings of an uncalibrated profile:
/// where to print the sheet (a build without the simulator cannot draw it) and the command.
pub const HOW_TO_CALIBRATE: &str = if SIM {
    "print a sheet with `traxbox tags calibration-sheet -o calib.svg` and run `traxbox calibrate --source v4l:/dev/video0 -o camera.toml` or `--images DIR` (docs/build-guide.md)"
} else {
    "print a sheet from a PC (`traxbox tags calibration-sheet -o calib.svg`) and run `traxbox calibrate --source v4l:/dev/video0 -o camera.toml` or `--images DIR` (docs/build-guide.md)"
};

/// A source or command that needs the simulator, asked of a build without the `sim` feature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoSim {
    /// What was asked for, as the user types it, e.g. "`--source sim`".
    pub what: &'static str,
    /// What this build can do instead (may be empty).
    pub instead: &'static str,
}

impl NoSim {
    /// `--source sim[:SCENARIO]` (run, doctor --preview) or `camera.device = "sim"`.
    pub const SOURCE: NoSim = NoSim {
        what: "`--source sim`",
        instead: "or use --source v4l:/dev/videoN (camera feature) or dir:PATH",
    };
    /// `traxbox sim render`.
    pub const SIM_RENDER: NoSim = NoSim {
        what: "`traxbox sim render`",
        instead: "",
    };
    /// `traxbox tags render`, `tags sheet` and `tags calibration-sheet`.
    pub const TAG_PRINTING: NoSim = NoSim {
        what: "printing tags (`traxbox tags render`, `tags sheet`, `tags calibration-sheet`)",
        instead: "or print them from a PC build; `traxbox tags list` works here",
    };
}

impl fmt::Display for NoSim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "this traxbox was built without the simulator: {} needs the `sim` feature \
             (cargo build -p traxbox --features sim)",
            self.what
        )?;
        if !self.instead.is_empty() {
            write!(f, "; {}", self.instead)?;
        }
        Ok(())
    }
}

impl std::error::Error for NoSim {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_sim_names_what_was_asked_the_feature_and_the_way_round() {
        assert_eq!(
            NoSim::SOURCE.to_string(),
            "this traxbox was built without the simulator: `--source sim` needs the `sim` \
             feature (cargo build -p traxbox --features sim); or use --source \
             v4l:/dev/videoN (camera feature) or dir:PATH"
        );
        assert_eq!(
            NoSim::SIM_RENDER.to_string(),
            "this traxbox was built without the simulator: `traxbox sim render` needs the \
             `sim` feature (cargo build -p traxbox --features sim)"
        );
        let e = NoSim::TAG_PRINTING;
        let text = e.to_string();
        assert!(
            text.contains(e.what) && text.contains("--features sim") && text.contains("; or "),
            "{text}"
        );
        assert_eq!(SIM, cfg!(feature = "sim"));
    }
}
