//! Typed traxbox profiles: camera, link, tracker parameters, tag roles and game start, in TOML.
//!
//! A profile is one TOML file (`/etc/traxbox/profile.toml` on a board). Every section and key
//! is optional and falls back to the defaults documented on each field, so a profile only
//! states what differs from a 640x480 webcam on a Raspberry Pi. Unknown keys are rejected by
//! name (a misspelt `exposure` must not be silently ignored), and every value is checked
//! against its range with an error that names the file, the key and what is expected.
//!
//! This crate knows nothing of the tracker: the `[tracker]` section mirrors its parameters as
//! plain fields, and the daemon converts them.
#![deny(unsafe_code)]
#![warn(missing_docs)]

use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// Why a profile could not be used; the message names the file, the key and the fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// The file could not be read.
    #[error("{file}: cannot read the profile: {source}: check the path (or pass --profile FILE)")]
    Read {
        /// File name as given.
        file: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The text is not valid TOML, or a key is unknown or has the wrong type.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// File name as given.
        file: String,
        /// 1-based line of the offending text.
        line: usize,
        /// 1-based column of the offending text.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// A value is out of range or inconsistent with another.
    #[error("{file}: {key} = {value}: expected {expected}")]
    Invalid {
        /// File name as given.
        file: String,
        /// Dotted key, e.g. `camera.width`.
        key: String,
        /// The value found, as written in TOML.
        value: String,
        /// What would be accepted.
        expected: String,
    },
}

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

/// Pixel formats the daemon can read in place (the Y plane of the buffer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PixelFormat {
    /// 8-bit grey, one byte per pixel.
    #[serde(rename = "GREY")]
    Grey,
    /// Packed YUV 4:2:2 (Y0 U Y1 V); the Y plane is every second byte.
    #[serde(rename = "YUYV")]
    Yuyv,
}

impl PixelFormat {
    /// The V4L2 fourcc code as four ASCII bytes.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Grey => *b"GREY",
            PixelFormat::Yuyv => *b"YUYV",
        }
    }

    /// Bytes per pixel in the packed buffer (1 GREY, 2 YUYV).
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            PixelFormat::Grey => 1,
            PixelFormat::Yuyv => 2,
        }
    }
}

impl fmt::Display for PixelFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PixelFormat::Grey => "GREY",
            PixelFormat::Yuyv => "YUYV",
        })
    }
}

/// `[camera]`: device, capture format, manual controls and lens model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Camera {
    /// Frame source: a V4L2 device path (`/dev/video0`, or `v4l:/dev/video0`), `sim[:SCENARIO]`
    /// for the simulator or `dir:PATH` for a directory of PNG frames. Default `/dev/video0`.
    pub device: String,
    /// Frame width in pixels (16..=8192, default 640).
    pub width: u32,
    /// Frame height in pixels (16..=8192, default 480).
    pub height: u32,
    /// Frames per second requested from the camera (1..=240, default 30).
    pub fps: u32,
    /// Pixel formats to ask for, in order of preference (default GREY then YUYV).
    pub formats: Vec<PixelFormat>,
    /// Manual controls; a missing one is left as the camera has it.
    pub controls: Controls,
    /// Horizontal field of view in degrees, used for the focal length when `intrinsics` is
    /// not given (20..=170, default 65: a common webcam).
    pub hfov_deg: f64,
    /// Calibrated pinhole intrinsics in pixels; default: from `hfov_deg`, centred.
    pub intrinsics: Option<Intrinsics>,
    /// Brown-Conrady distortion k1, k2, p1, p2, k3 (OpenCV order; default all 0).
    pub distortion: [f64; 5],
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            device: "/dev/video0".into(),
            width: 640,
            height: 480,
            fps: 30,
            formats: vec![PixelFormat::Grey, PixelFormat::Yuyv],
            controls: Controls::default(),
            hfov_deg: 65.0,
            intrinsics: None,
            distortion: [0.0; 5],
        }
    }
}

impl Camera {
    /// Whether the profile holds a calibration (`[camera.intrinsics]`), rather than the
    /// nominal pinhole from `hfov_deg`.
    pub fn is_calibrated(&self) -> bool {
        self.intrinsics.is_some()
    }

    /// The intrinsics to use: the calibrated ones, else a centred pinhole from `hfov_deg`.
    pub fn effective_intrinsics(&self) -> Intrinsics {
        if let Some(i) = self.intrinsics {
            return i;
        }
        let w = self.width as f64;
        let h = self.height as f64;
        let f = (w / 2.0) / (self.hfov_deg.to_radians() / 2.0).tan();
        Intrinsics {
            fx: f,
            fy: f,
            cx: (w - 1.0) / 2.0,
            cy: (h - 1.0) / 2.0,
        }
    }
}

/// `[camera.controls]`: manual V4L2 controls (long auto-exposure causes visible lag).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Controls {
    /// Manual exposure in units of 100 us (V4L2 `exposure_time_absolute`, 1..=10000);
    /// none leaves auto exposure on. 100 (10 ms) suits a lit room at 30 fps.
    pub exposure: Option<u32>,
    /// Manual gain in the camera's own units (0..=10000); none leaves it as it is.
    pub gain: Option<u32>,
    /// Manual focus in the camera's own units (0..=10000, V4L2 `focus_absolute`); none leaves
    /// autofocus on. Fixed focus stops the picture pumping when a hand passes.
    pub focus: Option<u32>,
}

/// Pinhole intrinsics in pixels (pixel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along x in pixels.
    pub fx: f64,
    /// Focal length along y in pixels.
    pub fy: f64,
    /// Principal point x in pixels.
    pub cx: f64,
    /// Principal point y in pixels.
    pub cy: f64,
}

/// `[link]`: where packets go.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Link {
    /// Sink: `serial:/dev/ttyX[@BAUD]`, `pty`, `file:PATH` or `stdout`
    /// (default `serial:/dev/ttyGS0`, the USB gadget serial port).
    pub sink: String,
    /// Serial baud rate when the sink does not name one (default 921600).
    pub baud: u32,
}

impl Default for Link {
    fn default() -> Self {
        Link {
            sink: "serial:/dev/ttyGS0".into(),
            baud: 921_600,
        }
    }
}

/// Baud rates Linux serial drivers set exactly.
pub const BAUD_RATES: &[u32] = &[
    9600, 19200, 38400, 57600, 115_200, 230_400, 460_800, 500_000, 576_000, 921_600, 1_000_000,
    1_152_000, 1_500_000, 2_000_000, 2_500_000, 3_000_000, 3_500_000, 4_000_000,
];

/// Adaptive threshold method (mirrors the tracker's `ThresholdMethod`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Threshold {
    /// Per-tile local minimum and maximum (robust to shadows and hot spots).
    Tiles,
    /// Wellner's running row average (cheap).
    Wellner,
}

/// `[tracker]`: detection parameters (units, ranges and effects as in the tracker's
/// `Params`). A key left out takes the tracker's own default, so a profile does not pin
/// values the tracker's tuning may improve; `max_tags` defaults to 32.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tracker {
    /// Threshold method, `"tiles"` or `"wellner"`.
    pub threshold: Option<Threshold>,
    /// Wellner history in pixels (8..=2048).
    pub wellner_window: Option<u16>,
    /// Wellner darkness percentage (1..=50).
    pub wellner_percent: Option<u8>,
    /// Tile side in pixels (4..=64).
    pub tile_size: Option<u16>,
    /// Grey levels of local contrast below which pixels are left out (0..=128).
    pub min_contrast: Option<u8>,
    /// Tiles: the local minimum must be this many percent below the maximum (0..=90).
    pub min_contrast_percent: Option<u8>,
    /// Smallest tag area in square pixels (16..=1000000).
    pub min_area_px: Option<u32>,
    /// Largest tag area as a fraction of the frame (0 < f <= 1).
    pub max_area_frac: Option<f32>,
    /// Bit errors corrected when reading a code (0..=1).
    pub max_bit_errors: Option<u8>,
    /// Smallest white-minus-black level on a tag (0..=128).
    pub min_tag_contrast: Option<u8>,
    /// Sub-pixel corners from fitted edges.
    pub refine_edges: Option<bool>,
    /// Tags reported per frame (1..=64, default 32).
    pub max_tags: Option<u16>,
}

/// `[tags]`: tag roles and printed size.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tags {
    /// Printed side length of the outer square in mm (5..=500, default 50).
    pub tag_mm: f64,
    /// ID of the board tag at the upper-left corner of the play area (default 0).
    pub board_ul: u16,
    /// ID of the board tag at the upper-right corner (default 1).
    pub board_ur: u16,
    /// ID of the board tag at the lower-right corner (default 2).
    pub board_lr: u16,
    /// ID of the start tag (default 3).
    pub start: u16,
    /// IDs of the track tags (default 4..=12: the rest of the dictionary).
    pub track: Vec<u16>,
}

impl Default for Tags {
    fn default() -> Self {
        Tags {
            tag_mm: 50.0,
            board_ul: 0,
            board_ur: 1,
            board_lr: 2,
            start: 3,
            track: (4..=12).collect(),
        }
    }
}

/// Largest tag ID a profile may name (9-bit codes); the daemon checks its own dictionary.
pub const MAX_TAG_ID: u16 = 511;

/// What starts a game.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartTrigger {
    /// The start tag held in view for `start_hold_s` (the thesis' rule).
    StartTag,
    /// A track tag placed ahead of the train.
    TrackAhead,
}

/// A track type a profile can deal (`[game] deck`, `[game] extra_tracks`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrackKind {
    /// Two connectors on opposite sides.
    Straight,
    /// A quarter circle between two adjacent sides.
    Turn,
    /// Two straight paths that cross.
    Crossing,
    /// Four connectors; the exit is rolled when the train enters.
    Random,
}

/// What the track IDs beyond the deck's length are (`[game] extra_tracks`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ExtraTracks {
    /// Spares: not dealt, the game ignores them (the default).
    Spare,
    /// Dealt as straights.
    Straight,
    /// Dealt as turns.
    Turn,
    /// Dealt as crossings.
    Crossing,
    /// Dealt as random tracks.
    Random,
}

/// The thesis's set: three straights, three turns, one crossing, one random track.
pub const THESIS_DECK: [TrackKind; 8] = [
    TrackKind::Straight,
    TrackKind::Straight,
    TrackKind::Straight,
    TrackKind::Turn,
    TrackKind::Turn,
    TrackKind::Turn,
    TrackKind::Crossing,
    TrackKind::Random,
];

/// `[game]`: how a game starts and what is dealt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Game {
    /// `"start_tag"` (default) or `"track_ahead"`.
    pub start_trigger: StartTrigger,
    /// Seconds the start tag must be in view in total (0.5..=60, default 5).
    pub start_hold_s: f64,
    /// The pieces dealt at every start, one per track ID, to IDs drawn at random (default
    /// the thesis's set: 3 straights, 3 turns, 1 crossing, 1 random). `tags.track` needs at
    /// least this many IDs (the game checks that).
    pub deck: Vec<TrackKind>,
    /// What the track IDs beyond the deck are: `"spare"` (default: not dealt) or a type.
    pub extra_tracks: ExtraTracks,
    /// Seconds the train's track may be off the table (lifted, or gone from view) before
    /// the game ends; the player sees the countdown (1..=30, default 5).
    pub carry_timeout_s: f64,
}

impl Default for Game {
    fn default() -> Self {
        Game {
            start_trigger: StartTrigger::StartTag,
            start_hold_s: 5.0,
            deck: THESIS_DECK.to_vec(),
            extra_tracks: ExtraTracks::Spare,
            carry_timeout_s: 5.0,
        }
    }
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

    /// Every out-of-range or inconsistent value, in file order.
    pub fn problems(&self, file: &str) -> Vec<ProfileError> {
        let mut c = Checker {
            file,
            out: Vec::new(),
        };
        let cam = &self.camera;
        c.check(
            "camera.device",
            &format!("{:?}", cam.device),
            !cam.device.trim().is_empty(),
            "a device path such as \"/dev/video0\", \"sim\" or \"dir:PATH\"",
        );
        c.range(
            "camera.width",
            cam.width,
            16,
            8192,
            "a width of 16..=8192 pixels",
        );
        c.range(
            "camera.height",
            cam.height,
            16,
            8192,
            "a height of 16..=8192 pixels",
        );
        c.check(
            "camera.width",
            &cam.width.to_string(),
            cam.width & 1 == 0 || !cam.formats.contains(&PixelFormat::Yuyv),
            "an even width (YUYV packs pixels in pairs)",
        );
        c.range("camera.fps", cam.fps, 1, 240, "1..=240 frames per second");
        let mut fmts = cam.formats.clone();
        fmts.dedup();
        c.check(
            "camera.formats",
            &format!(
                "{:?}",
                cam.formats
                    .iter()
                    .map(|f| f.to_string())
                    .collect::<Vec<_>>()
            ),
            !cam.formats.is_empty() && fmts.len() == cam.formats.len(),
            "a non-empty list of distinct formats from \"GREY\", \"YUYV\"",
        );
        if let Some(e) = cam.controls.exposure {
            c.range(
                "camera.controls.exposure",
                e,
                1,
                10_000,
                "1..=10000 (units of 100 us; 100 = 10 ms)",
            );
        }
        if let Some(g) = cam.controls.gain {
            c.range("camera.controls.gain", g, 0, 10_000, "0..=10000");
        }
        if let Some(f) = cam.controls.focus {
            c.range("camera.controls.focus", f, 0, 10_000, "0..=10000");
        }
        c.check(
            "camera.hfov_deg",
            &cam.hfov_deg.to_string(),
            (20.0..=170.0).contains(&cam.hfov_deg),
            "a horizontal field of view of 20..=170 degrees",
        );
        if let Some(i) = cam.intrinsics {
            let (w, h) = (cam.width as f64, cam.height as f64);
            for (key, v) in [("fx", i.fx), ("fy", i.fy)] {
                c.check(
                    &format!("camera.intrinsics.{key}"),
                    &v.to_string(),
                    v.is_finite() && v > 1.0 && v < 100.0 * w.max(h),
                    "a focal length in pixels, about width / (2 tan(HFOV/2)) (500 for 640 px at 65 deg)",
                );
            }
            c.check(
                "camera.intrinsics.cx",
                &i.cx.to_string(),
                i.cx.is_finite() && i.cx >= 0.0 && i.cx < w,
                &format!("a principal point inside the frame: 0 <= cx < {w}"),
            );
            c.check(
                "camera.intrinsics.cy",
                &i.cy.to_string(),
                i.cy.is_finite() && i.cy >= 0.0 && i.cy < h,
                &format!("a principal point inside the frame: 0 <= cy < {h}"),
            );
        }
        for (n, d) in cam.distortion.iter().enumerate() {
            c.check(
                &format!("camera.distortion[{n}]"),
                &d.to_string(),
                d.is_finite() && d.abs() <= 100.0,
                "a finite coefficient (k1, k2, p1, p2, k3 as OpenCV calibrates them)",
            );
        }
        c.check(
            "link.sink",
            &format!("{:?}", self.link.sink),
            !self.link.sink.trim().is_empty(),
            "\"serial:/dev/ttyX[@BAUD]\", \"pty\", \"file:PATH\" or \"stdout\"",
        );
        c.check(
            "link.baud",
            &self.link.baud.to_string(),
            BAUD_RATES.contains(&self.link.baud),
            &format!("a standard baud rate: {}", baud_list()),
        );
        let t = &self.tracker;
        let mut opt = |key: &str, v: Option<u32>, lo: u32, hi: u32, expected: &str| {
            if let Some(v) = v {
                c.range(key, v, lo, hi, expected);
            }
        };
        opt(
            "tracker.wellner_window",
            t.wellner_window.map(u32::from),
            8,
            2048,
            "8..=2048 pixels",
        );
        opt(
            "tracker.wellner_percent",
            t.wellner_percent.map(u32::from),
            1,
            50,
            "1..=50 percent",
        );
        opt(
            "tracker.tile_size",
            t.tile_size.map(u32::from),
            4,
            64,
            "4..=64 pixels",
        );
        opt(
            "tracker.min_contrast",
            t.min_contrast.map(u32::from),
            0,
            128,
            "0..=128 grey levels",
        );
        opt(
            "tracker.min_contrast_percent",
            t.min_contrast_percent.map(u32::from),
            0,
            90,
            "0..=90 percent",
        );
        opt(
            "tracker.min_area_px",
            t.min_area_px,
            16,
            1_000_000,
            "16..=1000000 square pixels",
        );
        opt(
            "tracker.max_bit_errors",
            t.max_bit_errors.map(u32::from),
            0,
            1,
            "0 or 1 (the dictionary corrects one bit)",
        );
        opt(
            "tracker.min_tag_contrast",
            t.min_tag_contrast.map(u32::from),
            0,
            128,
            "0..=128 grey levels",
        );
        opt(
            "tracker.max_tags",
            t.max_tags.map(u32::from),
            1,
            64,
            "1..=64 tags per frame",
        );
        if let Some(f) = t.max_area_frac {
            c.check(
                "tracker.max_area_frac",
                &f.to_string(),
                f > 0.0 && f <= 1.0,
                "a fraction of the frame: 0 < f <= 1",
            );
        }
        let g = &self.tags;
        c.check(
            "tags.tag_mm",
            &g.tag_mm.to_string(),
            (5.0..=500.0).contains(&g.tag_mm),
            "the printed outer square side, 5..=500 mm",
        );
        let roles = [
            ("tags.board_ul", g.board_ul),
            ("tags.board_ur", g.board_ur),
            ("tags.board_lr", g.board_lr),
            ("tags.start", g.start),
        ];
        for (n, (key, id)) in roles.iter().enumerate() {
            c.range(key, *id as u32, 0, MAX_TAG_ID as u32, "a tag ID 0..=511");
            if let Some((other, _)) = roles[..n].iter().find(|(_, o)| o == id) {
                c.check(
                    key,
                    &id.to_string(),
                    false,
                    &format!("an ID other than {other}'s: each role needs its own tag"),
                );
            }
            if g.track.contains(id) {
                c.check(
                    "tags.track",
                    &format!("{:?}", g.track),
                    false,
                    &format!("track IDs without {id}, which is already {key}"),
                );
            }
        }
        c.check(
            "tags.track",
            &format!("{:?}", g.track),
            !g.track.is_empty() && g.track.iter().all(|&i| i <= MAX_TAG_ID),
            "a non-empty list of tag IDs 0..=511",
        );
        c.check(
            "game.start_hold_s",
            &self.game.start_hold_s.to_string(),
            (0.5..=60.0).contains(&self.game.start_hold_s),
            "0.5..=60 seconds",
        );
        // The deck's length against tags.track is the game's check (trax-game names both
        // keys): the box does not deal, and must not refuse a profile for it.
        c.check(
            "game.deck",
            &format!("{:?}", self.game.deck),
            !self.game.deck.is_empty(),
            "a non-empty list of \"straight\", \"turn\", \"crossing\", \"random\"",
        );
        c.check(
            "game.carry_timeout_s",
            &self.game.carry_timeout_s.to_string(),
            (1.0..=30.0).contains(&self.game.carry_timeout_s),
            "1..=30 seconds",
        );
        c.out
    }
}

/// The accepted baud rates as one comma-separated line.
pub fn baud_list() -> String {
    BAUD_RATES
        .iter()
        .map(|b| b.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

struct Checker<'a> {
    file: &'a str,
    out: Vec<ProfileError>,
}

impl Checker<'_> {
    fn check(&mut self, key: &str, value: &str, ok: bool, expected: &str) {
        if !ok {
            self.out.push(ProfileError::Invalid {
                file: self.file.to_string(),
                key: key.to_string(),
                value: value.to_string(),
                expected: expected.to_string(),
            });
        }
    }

    fn range(&mut self, key: &str, v: u32, lo: u32, hi: u32, expected: &str) {
        self.check(key, &v.to_string(), (lo..=hi).contains(&v), expected);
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
        assert_eq!(p.link.baud, 921_600);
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
