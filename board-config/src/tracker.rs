//! `[tracker]`: the tracker's parameters as a profile sets them, checked against the ranges
//! defined once in `trax_model::params`.

use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;
use trax_model::params::{
    MAX_AREA_FRAC, MAX_BIT_ERRORS, MIN_AREA_PX, MIN_CONTRAST, MIN_CONTRAST_PERCENT,
    MIN_TAG_CONTRAST, TILE_SIZE, WELLNER_PERCENT, WELLNER_WINDOW,
};

use crate::check::Checker;

/// Allowed `max_tags`: a Frame on the wire holds at most [`trax_model::limits::MAX_TAGS`]
/// tags, so a board asked for more would have to leave some out.
pub const TAGS_PER_FRAME: RangeInclusive<u16> = 1..=(trax_model::limits::MAX_TAGS as u16);

/// Allowed `budget_decodes`: quads the first pass decodes a frame.
pub const BUDGET_DECODES: RangeInclusive<u16> = 1..=1024;
/// Allowed `budget_windows`: second-chance windows a frame (0: none).
pub const BUDGET_WINDOWS: RangeInclusive<u16> = 0..=256;
/// Allowed `budget_window_pixels`: pixels of a frame's second-chance windows together (up to
/// four 640x480 frames' worth).
pub const BUDGET_WINDOW_PIXELS: RangeInclusive<u32> = 0..=1_228_800;
/// Allowed `budget_window_border_pixels`: the work of a frame's second-chance windows
/// together, in border steps (the borders followed and traced, and one for every 16 pixels
/// thresholded).
pub const BUDGET_WINDOW_BORDER_PIXELS: RangeInclusive<u32> = 0..=1_228_800;
/// Allowed `budget_border_pixels`: border pixels traced in a frame's first pass and its
/// second-chance windows' work (as in `budget_window_border_pixels`) together.
pub const BUDGET_BORDER_PIXELS: RangeInclusive<u32> = 0..=1_228_800;
/// Allowed `budget_bitten_borders`: borders walked for bitten quads a frame (0: none).
pub const BUDGET_BITTEN_BORDERS: RangeInclusive<u16> = 0..=64;
/// Allowed `budget_partial_reads`: reads through a cover a frame (0: none).
pub const BUDGET_PARTIAL_READS: RangeInclusive<u16> = 0..=64;
/// Allowed `budget_interiors`: holes looked at a frame for a tag whose border joined a
/// cover (0: none).
pub const BUDGET_INTERIORS: RangeInclusive<u16> = 0..=32;
/// Allowed `budget_known_searches`: missed tracks searched for a frame (the tracker follows
/// at most 16).
pub const BUDGET_KNOWN_SEARCHES: RangeInclusive<u16> = 0..=16;

/// Adaptive threshold method, named `"tiles"` or `"wellner"` in a profile: the model's
/// [`trax_model::params::ThresholdMethod`], re-exported under the profile's name for it.
pub use trax_model::params::ThresholdMethod as Threshold;

/// `[tracker]`: detection parameters (units, ranges and effects as in the tracker's
/// `Params`; each range is the `trax_model::params` constant named). A key left out takes the
/// tracker's own default, so a profile does not pin values the tracker's tuning may improve;
/// `max_tags` defaults to 32.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tracker {
    /// Threshold method, `"tiles"` or `"wellner"`.
    pub threshold: Option<Threshold>,
    /// Wellner history in pixels ([`WELLNER_WINDOW`]: 8..=2048).
    pub wellner_window: Option<u16>,
    /// Wellner darkness percentage ([`WELLNER_PERCENT`]: 0..=50).
    pub wellner_percent: Option<u8>,
    /// Tile side in pixels ([`TILE_SIZE`]: 4..=64).
    pub tile_size: Option<u16>,
    /// Grey levels of local contrast below which pixels are left out ([`MIN_CONTRAST`]:
    /// 0..=128).
    pub min_contrast: Option<u8>,
    /// Tiles: the local minimum must be this many percent below the maximum
    /// ([`MIN_CONTRAST_PERCENT`]: 0..=90).
    pub min_contrast_percent: Option<u8>,
    /// Smallest tag area in square pixels ([`MIN_AREA_PX`]: 16..=1000000).
    pub min_area_px: Option<u32>,
    /// Largest tag area as a fraction of the frame ([`MAX_AREA_FRAC`]: 0.001..=1).
    pub max_area_frac: Option<f32>,
    /// Bit errors corrected when reading a code ([`MAX_BIT_ERRORS`]: 0..=1).
    pub max_bit_errors: Option<u8>,
    /// Smallest white-minus-black level on a tag ([`MIN_TAG_CONTRAST`]: 0..=128).
    pub min_tag_contrast: Option<u8>,
    /// Sub-pixel corners from fitted edges.
    pub refine_edges: Option<bool>,
    /// Tags reported per frame ([`TAGS_PER_FRAME`]: 1..=32, default 32).
    pub max_tags: Option<u16>,
    /// The frame budget (the tracker's `Budget`): quads decoded a frame
    /// ([`BUDGET_DECODES`], default 128).
    pub budget_decodes: Option<u16>,
    /// Second-chance windows a frame ([`BUDGET_WINDOWS`], default 24).
    pub budget_windows: Option<u16>,
    /// Pixels of a frame's second-chance windows ([`BUDGET_WINDOW_PIXELS`], default 102400).
    pub budget_window_pixels: Option<u32>,
    /// Their work in border steps: the borders followed and traced, and one for every 16
    /// pixels thresholded ([`BUDGET_WINDOW_BORDER_PIXELS`], default 32000).
    pub budget_window_border_pixels: Option<u32>,
    /// Border pixels traced in a frame's first pass and its windows' work together; the
    /// windows get what the first pass left ([`BUDGET_BORDER_PIXELS`], default 48000).
    pub budget_border_pixels: Option<u32>,
    /// Borders walked for bitten quads a frame ([`BUDGET_BITTEN_BORDERS`], default 32).
    pub budget_bitten_borders: Option<u16>,
    /// Reads through a cover a frame ([`BUDGET_PARTIAL_READS`], default 16).
    pub budget_partial_reads: Option<u16>,
    /// Holes looked at a frame for a tag whose border joined a cover
    /// ([`BUDGET_INTERIORS`], default 6).
    pub budget_interiors: Option<u16>,
    /// Missed tracks searched for a frame ([`BUDGET_KNOWN_SEARCHES`], default 6).
    pub budget_known_searches: Option<u16>,
}

impl Tracker {
    /// Reports every `[tracker]` value outside its range to `c`.
    pub(crate) fn check(&self, c: &mut Checker) {
        /// `key = v` against `range`, when the key is given; `unit` follows the range.
        fn opt<T: PartialOrd + std::fmt::Display>(
            c: &mut Checker,
            key: &str,
            v: Option<T>,
            range: &RangeInclusive<T>,
            unit: &str,
        ) {
            if let Some(v) = v {
                let expected = format!("{}..={}{unit}", range.start(), range.end());
                c.range(key, v, range, &expected);
            }
        }
        opt(
            c,
            "tracker.wellner_window",
            self.wellner_window,
            &WELLNER_WINDOW,
            " pixels",
        );
        opt(
            c,
            "tracker.wellner_percent",
            self.wellner_percent,
            &WELLNER_PERCENT,
            " percent",
        );
        opt(
            c,
            "tracker.tile_size",
            self.tile_size,
            &TILE_SIZE,
            " pixels",
        );
        opt(
            c,
            "tracker.min_contrast",
            self.min_contrast,
            &MIN_CONTRAST,
            " grey levels",
        );
        opt(
            c,
            "tracker.min_contrast_percent",
            self.min_contrast_percent,
            &MIN_CONTRAST_PERCENT,
            " percent",
        );
        opt(
            c,
            "tracker.min_area_px",
            self.min_area_px,
            &MIN_AREA_PX,
            " square pixels",
        );
        opt(
            c,
            "tracker.max_bit_errors",
            self.max_bit_errors,
            &MAX_BIT_ERRORS,
            " (the dictionary corrects one bit)",
        );
        opt(
            c,
            "tracker.min_tag_contrast",
            self.min_tag_contrast,
            &MIN_TAG_CONTRAST,
            " grey levels",
        );
        opt(
            c,
            "tracker.max_tags",
            self.max_tags,
            &TAGS_PER_FRAME,
            " tags per frame (a Frame holds at most that many)",
        );
        opt(
            c,
            "tracker.budget_decodes",
            self.budget_decodes,
            &BUDGET_DECODES,
            " quads a frame",
        );
        opt(
            c,
            "tracker.budget_windows",
            self.budget_windows,
            &BUDGET_WINDOWS,
            " windows a frame",
        );
        opt(
            c,
            "tracker.budget_window_pixels",
            self.budget_window_pixels,
            &BUDGET_WINDOW_PIXELS,
            " pixels a frame",
        );
        opt(
            c,
            "tracker.budget_window_border_pixels",
            self.budget_window_border_pixels,
            &BUDGET_WINDOW_BORDER_PIXELS,
            " border pixels a frame",
        );
        opt(
            c,
            "tracker.budget_border_pixels",
            self.budget_border_pixels,
            &BUDGET_BORDER_PIXELS,
            " border pixels a frame",
        );
        opt(
            c,
            "tracker.budget_bitten_borders",
            self.budget_bitten_borders,
            &BUDGET_BITTEN_BORDERS,
            " borders a frame",
        );
        opt(
            c,
            "tracker.budget_partial_reads",
            self.budget_partial_reads,
            &BUDGET_PARTIAL_READS,
            " reads a frame",
        );
        opt(
            c,
            "tracker.budget_interiors",
            self.budget_interiors,
            &BUDGET_INTERIORS,
            " holes a frame",
        );
        opt(
            c,
            "tracker.budget_known_searches",
            self.budget_known_searches,
            &BUDGET_KNOWN_SEARCHES,
            " tracks a frame",
        );
        if let Some(f) = self.max_area_frac {
            let expected = format!(
                "a fraction of the frame: {}..={}",
                MAX_AREA_FRAC.start(),
                MAX_AREA_FRAC.end()
            );
            c.range("tracker.max_area_frac", f, &MAX_AREA_FRAC, &expected);
        }
    }
}
