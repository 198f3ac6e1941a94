//! Typed traxbox profiles: camera, link, tracker parameters, tag roles and game start, in TOML.
//!
//! A profile is one TOML file (`/etc/traxbox/profile.toml` on a board). Every section and key
//! is optional and falls back to the defaults documented on each field, so a profile only
//! states what differs from a 640x480 webcam on a Raspberry Pi. Unknown keys are rejected by
//! name (a misspelt `exposure` must not be silently ignored), and every value is checked
//! against its range with an error that names the file, the key and what is expected.
//!
//! This crate knows nothing of the tracker: the `[tracker]` section mirrors its parameters as
//! plain fields, checked against the ranges `trax_model::params` defines once for the tracker,
//! the wire and profiles, and the daemon converts them.
//!
//! One module per section (`camera`, `link`, `tracker`, `tags`, `game`), each with its types
//! and its checks; every public name is re-exported here.
#![deny(unsafe_code)]
#![warn(missing_docs)]

mod camera;
mod check;
mod error;
mod game;
mod link;
mod tags;
mod tracker;

pub use camera::{Camera, Controls, Intrinsics, PixelFormat};
pub use error::ProfileError;
pub use game::{ExtraTracks, Game, StartTrigger, TrackKind, THESIS_DECK};
pub use link::{
    baud_list, Link, TcpAddr, TcpAddrError, BAUD_RATES, DEFAULT_BAUD, DEFAULT_TCP_PORT, TCP_FORMS,
};
pub use tags::{Tags, MAX_TAG_ID};
pub use tracker::{
    Threshold, Tracker, BUDGET_BITTEN_BORDERS, BUDGET_BORDER_PIXELS, BUDGET_DECODES,
    BUDGET_KNOWN_SEARCHES, BUDGET_PARTIAL_READS, BUDGET_WINDOWS, BUDGET_WINDOW_BORDER_PIXELS,
    BUDGET_WINDOW_PIXELS, TAGS_PER_FRAME,
};

use check::Checker;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A complete profile; see each section for its keys and defaults.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Profile {
    /// The camera and its lens.
    pub camera: Camera,
    /// The link to the game PC.
    pub link: Link,
    /// Tracker parameters.
    pub tracker: Tracker,
    /// Which tag IDs play which role.
    pub tags: Tags,
    /// How a game is started.
    pub game: Game,
}

impl Profile {
    /// Reads, parses and validates the profile at `path`.
    pub fn load(path: &Path) -> Result<Profile, ProfileError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ProfileError::Read {
            file: file.clone(),
            source,
        })?;
        Profile::from_toml(&text, &file)
    }

    /// Parses and validates `text`; `file` is the name used in error messages.
    pub fn from_toml(text: &str, file: &str) -> Result<Profile, ProfileError> {
        let profile: Profile = toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|s| line_column(text, s.start))
                .unwrap_or((1, 1));
            ProfileError::Parse {
                file: file.to_string(),
                line,
                column,
                message: e.message().trim().to_string(),
            }
        })?;
        profile.validate(file)?;
        Ok(profile)
    }

    /// The profile as TOML text (every key, defaults included).
    pub fn to_toml(&self) -> String {
        // Serialising plain structs of numbers, strings and arrays cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every value; returns the first problem (see [`Profile::problems`] for all).
    pub fn validate(&self, file: &str) -> Result<(), ProfileError> {
        match self.problems(file).into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every out-of-range or inconsistent value, in file order (one check per section).
    pub fn problems(&self, file: &str) -> Vec<ProfileError> {
        let mut c = Checker::new(file);
        self.camera.check(&mut c);
        self.link.check(&mut c);
        self.tracker.check(&mut c);
        self.tags.check(&mut c);
        self.game.check(&mut c);
        c.into_problems()
    }
}

/// 1-based line and column (in characters) of byte offset `at` in `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let at = at.min(text.len());
    let before = text.get(..at).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        match Profile::from_toml(text, "profile.toml") {
            Ok(p) => panic!("accepted {p:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn empty_profile_is_the_defaults() {
        let p = Profile::from_toml("", "p.toml").unwrap();
        assert_eq!(p, Profile::default());
        assert_eq!(
            (p.camera.width, p.camera.height, p.camera.fps),
            (640, 480, 30)
        );
        assert_eq!((p.link.baud, DEFAULT_BAUD), (921_600, 921_600));
        assert_eq!(p.link.port, None);
        assert_eq!(p.tags.track.len(), 9);
        assert_eq!(p.game.deck, THESIS_DECK);
        assert_eq!(p.game.extra_tracks, ExtraTracks::Spare);
    }

    #[test]
    fn game_section_names_deck_extras_and_carry_time() {
        let p = Profile::from_toml(
            "[game]\nstart_trigger = \"track_ahead\"\ndeck = [\"turn\", \"random\"]\n\
             extra_tracks = \"straight\"\ncarry_timeout_s = 3.0\n",
            "p.toml",
        )
        .unwrap();
        assert_eq!(p.game.start_trigger, StartTrigger::TrackAhead);
        assert_eq!(p.game.deck, [TrackKind::Turn, TrackKind::Random]);
        assert_eq!(p.game.extra_tracks, ExtraTracks::Straight);
        assert_eq!(p.game.carry_timeout_s, 3.0);
        let e = err("[game]\ndeck = []\n");
        assert!(
            e.starts_with("profile.toml: game.deck = []: expected a non-empty"),
            "{e}"
        );
        let e = err("[game]\ncarry_timeout_s = 0.0\n");
        assert!(e.contains("game.carry_timeout_s = 0"), "{e}");
        let e = err("[game]\ndeck = [\"loop\"]\n");
        assert!(e.contains("loop") && e.contains("straight"), "{e}");
    }

    #[test]
    fn shipped_profiles_load() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles");
        let rpi = Profile::load(&dir.join("rpi4-usb-webcam.toml")).unwrap();
        assert_eq!(rpi.camera.device, "/dev/video0");
        assert_eq!(rpi.link.sink, "serial:/dev/ttyGS0");
        assert_eq!(rpi.camera.controls.exposure, Some(100));
        let sim = Profile::load(&dir.join("sim.toml")).unwrap();
        assert!(sim.camera.device.starts_with("sim"));
        assert_eq!((sim.camera.width, sim.camera.height), (640, 480));
    }

    #[test]
    fn zero_width_names_file_key_and_range() {
        assert_eq!(
            err("[camera]\nwidth = 0\n"),
            "profile.toml: camera.width = 0: expected a width of 16..=8192 pixels"
        );
    }

    #[test]
    fn unknown_key_is_named_with_its_position() {
        let e = err("[camera]\nwidth = 640\nexposure = 100\n");
        assert!(
            e.starts_with("profile.toml:3:1: unknown field `exposure`"),
            "{e}"
        );
        let e = err("[camra]\n");
        assert!(e.contains("unknown field `camra`"), "{e}");
    }

    #[test]
    fn syntax_and_type_errors_give_line_and_column() {
        let e = err("[link]\nbaud = \"fast\"\n");
        assert!(e.starts_with("profile.toml:2:8:"), "{e}");
        let e = err("[camera]\nwidth = 640\nheight = \n");
        assert!(e.starts_with("profile.toml:3:10:"), "{e}");
        let e = err("[camera]\nformats = [\"MJPG\"]\n");
        assert!(e.contains("MJPG") && e.contains("GREY"), "{e}");
    }

    #[test]
    fn link_port_is_the_game_pcs_end_and_not_empty() {
        let p = Profile::from_toml("[link]\nport = \"/dev/ttyACM0\"\nbaud = 115200\n", "p.toml")
            .unwrap();
        assert_eq!(p.link.port.as_deref(), Some("/dev/ttyACM0"));
        assert_eq!((p.link.baud, p.link.sink_baud()), (115_200, 115_200));
        let back = Profile::from_toml(&p.to_toml(), "x").unwrap();
        assert_eq!(back, p);
        let e = err("[link]\nport = \" \"\n");
        assert!(
            e.starts_with("profile.toml: link.port = \" \": expected the game PC's serial port"),
            "{e}"
        );
    }

    #[test]
    fn bad_baud_lists_the_rates() {
        let e = err("[link]\nbaud = 921601\n");
        assert!(
            e.starts_with("profile.toml: link.baud = 921601: expected a standard baud rate: 9600,"),
            "{e}"
        );
    }

    #[test]
    fn duplicate_roles_are_rejected() {
        let e = err("[tags]\nboard_ul = 20\nboard_ur = 20\n");
        assert!(
            e.contains("tags.board_ur = 20") && e.contains("tags.board_ul"),
            "{e}"
        );
        let e = err("[tags]\nstart = 7\n");
        assert!(e.contains("tags.track") && e.contains("7"), "{e}");
    }

    #[test]
    fn all_problems_are_listed() {
        let p: Profile =
            toml::from_str("[camera]\nfps = 0\nhfov_deg = 5.0\n[game]\nstart_hold_s = 0.0\n")
                .unwrap();
        let keys: Vec<String> = p
            .problems("x")
            .into_iter()
            .map(|e| match e {
                ProfileError::Invalid { key, .. } => key,
                other => other.to_string(),
            })
            .collect();
        assert_eq!(keys, ["camera.fps", "camera.hfov_deg", "game.start_hold_s"]);
    }

    #[test]
    fn calibrate_output_loads_as_a_profile() {
        let text = "[camera]\nwidth = 640\nheight = 480\ndistortion = [-0.3, 0.09, 0.0001, 0.0, 0.0]\n\n[camera.intrinsics]\nfx = 520.0\nfy = 523.0\ncx = 337.0\ncy = 226.0\n";
        let p = Profile::from_toml(text, "camera.toml").expect("loads");
        assert!(p.camera.is_calibrated());
        assert!(!Profile::default().camera.is_calibrated());
        assert_eq!(p.camera.effective_intrinsics().cx, 337.0);
        assert_eq!(p.camera.distortion[0], -0.3);
    }

    #[test]
    fn intrinsics_from_fov_and_checked() {
        let p = Profile::default();
        let i = p.camera.effective_intrinsics();
        // 320 / tan(32.5 deg) = 502.3 px.
        assert!((i.fx - 502.3).abs() < 0.1, "{}", i.fx);
        assert_eq!((i.cx, i.cy), (319.5, 239.5));
        let e = err("[camera.intrinsics]\nfx = 500.0\nfy = 500.0\ncx = 700.0\ncy = 240.0\n");
        assert!(e.contains("camera.intrinsics.cx = 700"), "{e}");
    }

    #[test]
    fn round_trips_through_toml() {
        let mut p = Profile::default();
        p.camera.controls.exposure = Some(120);
        p.tags.track = vec![4, 5, 6];
        let back = Profile::from_toml(&p.to_toml(), "x").unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn missing_file_says_which() {
        let e = Profile::load(Path::new("/nonexistent/p.toml")).unwrap_err();
        assert!(e
            .to_string()
            .starts_with("/nonexistent/p.toml: cannot read the profile"));
    }
}
