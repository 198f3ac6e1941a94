//! Tracker parameters (units, typical values, effect) and start-up limits, with defaults and
//! ranges.
//!
//! Every tunable's range is a named constant, and [`Params::validate`] checks them all. The
//! ranges, defaults and threshold methods of the parameters a profile or a wire `Config` can
//! set are defined once in [`trax_model::params`] (what the tracker, the wire and
//! board-config share) and re-exported here; the others are defined here. [`crate::track::TrackParams::validate`] does the same for tracking.

use core::fmt;
use core::ops::RangeInclusive;

pub use crate::budget::Budget;

use trax_model::params as shared;
pub use trax_model::params::{
    ThresholdMethod, MAX_AREA_FRAC, MAX_BIT_ERRORS, MIN_AREA_PX, MIN_CONTRAST,
    MIN_CONTRAST_PERCENT, MIN_TAG_CONTRAST, TILE_SIZE, WELLNER_PERCENT, WELLNER_WINDOW,
};

/// Allowed `tile_spread` in tiles (3 spreads over 7 x 7 tiles).
pub const TILE_SPREAD: RangeInclusive<u8> = 0..=3;
/// Allowed `split_percent`: the threshold stays at least a tenth of the local range away
/// from the minimum and the maximum.
pub const SPLIT_PERCENT: RangeInclusive<u8> = 10..=90;
/// Allowed `smooth_noise` (every value: 0 never smooths, above 100 hardly ever).
pub const SMOOTH_NOISE: RangeInclusive<u8> = 0..=255;
/// Allowed `smooth_twice` (every value: 255 never smooths twice).
pub const SMOOTH_TWICE: RangeInclusive<u8> = 0..=255;
/// Allowed `gamma`: a linear sensor (1.0) up to a steep tone curve (3.0). A value below 1 is
/// usually the encoding exponent (1 / 2.2) given instead of the camera's gamma.
pub const GAMMA: RangeInclusive<f32> = 1.0..=3.0;

/// A parameter value or range bound as it is reported in a [`ParamError`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Num {
    /// An integer parameter.
    Int(u64),
    /// A real parameter (may be NaN when that was the value given).
    Real(f32),
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Num::Int(v) => write!(f, "{v}"),
            Num::Real(v) => write!(f, "{v}"),
        }
    }
}

impl From<u8> for Num {
    fn from(v: u8) -> Num {
        Num::Int(v.into())
    }
}

impl From<u16> for Num {
    fn from(v: u16) -> Num {
        Num::Int(v.into())
    }
}

impl From<u32> for Num {
    fn from(v: u32) -> Num {
        Num::Int(v.into())
    }
}

impl From<usize> for Num {
    fn from(v: usize) -> Num {
        Num::Int(v as u64)
    }
}

impl From<f32> for Num {
    fn from(v: f32) -> Num {
        Num::Real(v)
    }
}

/// A tracker or tracking parameter outside its range: which one, its value and the range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamError {
    /// The field's name as in [`Params`] or [`crate::track::TrackParams`], e.g.
    /// `"wellner_percent"`.
    pub field: &'static str,
    /// The value given.
    pub value: Num,
    /// Smallest value allowed.
    pub min: Num,
    /// Largest value allowed.
    pub max: Num,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} = {} is out of range: use {}..={}",
            self.field, self.value, self.min, self.max
        )
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ParamError {}

/// `Ok` when `value` lies in `range`, else the [`ParamError`] naming `field` (NaN never does).
pub(crate) fn check<T>(
    field: &'static str,
    value: T,
    range: &RangeInclusive<T>,
) -> Result<(), ParamError>
where
    T: Copy + PartialOrd + Into<Num>,
{
    if range.contains(&value) {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value: value.into(),
            min: (*range.start()).into(),
            max: (*range.end()).into(),
        })
    }
}

/// User-tunable detection parameters; see each field for unit, range and effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Threshold method. Default [`ThresholdMethod::Tiles`] (measured better on all six
    /// simulator scenarios, see the README).
    pub threshold: ThresholdMethod,
    /// Wellner history length in pixels (the running average covers about this many pixels;
    /// [`WELLNER_WINDOW`]). Typical width/8 for text; tags are large dark areas, so the
    /// default is width/4 = 160.
    pub wellner_window: u16,
    /// Wellner: a pixel is ink when darker than `100 - wellner_percent` % of the average
    /// ([`WELLNER_PERCENT`]). Typical 15; raise for noisy frames.
    pub wellner_percent: u8,
    /// Tile side in pixels for [`ThresholdMethod::Tiles`] ([`TILE_SIZE`], default 8). Larger
    /// tiles smooth more but blur thresholds across shadow edges.
    pub tile_size: u16,
    /// Tiles: how many tiles around each tile its minimum and maximum are spread over
    /// (0 = the tile alone, 1 = 3 x 3; [`TILE_SPREAD`], default 1). Wider is smoother;
    /// narrower keeps a hard shadow edge from darkening the paper beside it.
    pub tile_spread: u8,
    /// Tiles: where between the local minimum (0) and maximum (100) the threshold sits
    /// ([`SPLIT_PERCENT`], default 40; 50 is used where the contrast is under four times the
    /// sensor noise). Below the middle keeps paper beside a hard shadow line as paper
    /// (half_shadow 0.875 at 50, 0.948 at 40), at the cost of thinner ink in the binary
    /// image; the corners are refined on the grey image either way.
    pub split_percent: u8,
    /// Tiles: the frame is thresholded from its 3 x 3 average when its noise range (the
    /// spread of the quietest quarter of the 8 x 8 tiles, clipped tiles left out; at least
    /// 6 grey levels) reaches this many percent of its edge contrast (the spread that one
    /// tile in twenty reaches; [`SMOOTH_NOISE`]): default 18, 0 = never. A dim room needs
    /// it, since noise there breaks thin ink into fragments; a bright frame with the same
    /// noise does not, nor does a dark table, where the tags' paper is the only light.
    /// Smoothing costs about 2 M instructions per frame.
    pub smooth_noise: u8,
    /// Tiles: noise range, in percent of the edge contrast, from which the smoothed frame
    /// is averaged once more (3 x 3 twice, about a 5 x 5 kernel) for the threshold only
    /// ([`SMOOTH_TWICE`], default 40; 255 = never).
    pub smooth_twice: u8,
    /// Grey levels between local minimum and maximum below which pixels are left out
    /// ([`MIN_CONTRAST`], default 12; raise for very noisy frames, lower for very dim ones).
    pub min_contrast: u8,
    /// Tiles: the local minimum must also be at least this many percent below the local
    /// maximum ([`MIN_CONTRAST_PERCENT`], default 35). Ink is far darker than paper even
    /// after gamma, while smooth light gradients and sensor noise stay within a few percent:
    /// they are left out.
    pub min_contrast_percent: u8,
    /// Smallest quad area in pixels accepted as a tag (the thesis used 1000 at 640x480;
    /// [`MIN_AREA_PX`], default 150 keeps tags of about 14 px). Smaller means more candidates
    /// to test.
    pub min_area_px: u32,
    /// Largest quad area as a fraction of the frame ([`MAX_AREA_FRAC`]: 0.001..=1, default
    /// 0.5).
    pub max_area_frac: f32,
    /// Bit errors corrected when reading the code ([`MAX_BIT_ERRORS`]: 0 or 1, default 1).
    pub max_bit_errors: u8,
    /// Smallest difference between the tag's white and black levels in grey levels
    /// ([`MIN_TAG_CONTRAST`], default 10).
    pub min_tag_contrast: u8,
    /// Gamma of the camera's tone curve (default 2.2, as webcams' sRGB/BT.709-like output;
    /// 1.0 for a linear sensor; [`GAMMA`]). Edges are located in linear light, where a blurred
    /// edge is symmetric; locating them on gamma-encoded levels pulls corners ~0.3 px into
    /// the ink.
    pub gamma: f32,
    /// Refine corners from fitted edge lines (default true). Off gives integer polygon corners.
    pub refine_edges: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            threshold: shared::DEFAULT_THRESHOLD,
            wellner_window: shared::DEFAULT_WELLNER_WINDOW,
            wellner_percent: shared::DEFAULT_WELLNER_PERCENT,
            tile_size: shared::DEFAULT_TILE_SIZE,
            tile_spread: 1,
            split_percent: 40,
            smooth_noise: 18,
            smooth_twice: 40,
            min_contrast: shared::DEFAULT_MIN_CONTRAST,
            min_contrast_percent: shared::DEFAULT_MIN_CONTRAST_PERCENT,
            min_area_px: shared::DEFAULT_MIN_AREA_PX,
            max_area_frac: shared::DEFAULT_MAX_AREA_PERMILLE as f32 / 1000.0,
            max_bit_errors: shared::DEFAULT_MAX_BIT_ERRORS,
            min_tag_contrast: shared::DEFAULT_MIN_TAG_CONTRAST,
            gamma: 2.2,
            refine_edges: shared::DEFAULT_REFINE_EDGES,
        }
    }
}

impl Params {
    /// Checks every field against its range; the first field out of range is the error
    /// (fields in declaration order). The threshold method and `refine_edges` cannot be out
    /// of range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("wellner_window", self.wellner_window, &WELLNER_WINDOW)?;
        check("wellner_percent", self.wellner_percent, &WELLNER_PERCENT)?;
        check("tile_size", self.tile_size, &TILE_SIZE)?;
        check("tile_spread", self.tile_spread, &TILE_SPREAD)?;
        check("split_percent", self.split_percent, &SPLIT_PERCENT)?;
        check("smooth_noise", self.smooth_noise, &SMOOTH_NOISE)?;
        check("smooth_twice", self.smooth_twice, &SMOOTH_TWICE)?;
        check("min_contrast", self.min_contrast, &MIN_CONTRAST)?;
        check(
            "min_contrast_percent",
            self.min_contrast_percent,
            &MIN_CONTRAST_PERCENT,
        )?;
        check("min_area_px", self.min_area_px, &MIN_AREA_PX)?;
        check("max_area_frac", self.max_area_frac, &MAX_AREA_FRAC)?;
        check("max_bit_errors", self.max_bit_errors, &MAX_BIT_ERRORS)?;
        check("min_tag_contrast", self.min_tag_contrast, &MIN_TAG_CONTRAST)?;
        check("gamma", self.gamma, &GAMMA)
    }
}

/// Capacities fixed at start-up; a frame that exceeds one is reported as truncated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Tags reported per frame (default [`MAX_TAGS`]).
    pub max_tags: usize,
    /// Contour points held per frame across all borders (default 2^18).
    pub max_contour_points: usize,
    /// Borders (outer and hole) held per frame (default 8192).
    pub max_contours: usize,
    /// Each content-driven stage's share of a frame's work ([`Budget::DEFAULT`]).
    pub budget: Budget,
}

/// Default tags per frame: the most a wire Frame carries ([`trax_model::limits::MAX_TAGS`]).
pub use trax_model::limits::MAX_TAGS;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_tags: MAX_TAGS,
            max_contour_points: 1 << 18,
            max_contours: 8192,
            budget: Budget::DEFAULT,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(Params::default().validate(), Ok(()));
    }

    #[test]
    fn error_names_field_value_and_range() {
        let p = Params {
            wellner_percent: 51,
            ..Params::default()
        };
        let e = p.validate().unwrap_err();
        assert_eq!(
            e,
            ParamError {
                field: "wellner_percent",
                value: Num::Int(51),
                min: Num::Int(0),
                max: Num::Int(50),
            }
        );
        assert_eq!(
            alloc::format!("{e}"),
            "wellner_percent = 51 is out of range: use 0..=50"
        );
        let p = Params {
            max_area_frac: 0.0,
            ..Params::default()
        };
        assert_eq!(
            alloc::format!("{}", p.validate().unwrap_err()),
            "max_area_frac = 0 is out of range: use 0.001..=1"
        );
    }

    #[test]
    fn tracker_only_ranges_are_checked_at_both_ends() {
        let d = Params::default();
        let field = |p: Params| p.validate().map_err(|e| e.field);
        assert_eq!(
            field(Params {
                tile_spread: 3,
                ..d
            }),
            Ok(())
        );
        assert_eq!(
            field(Params {
                tile_spread: 4,
                ..d
            }),
            Err("tile_spread")
        );
        assert_eq!(
            field(Params {
                split_percent: 10,
                ..d
            }),
            Ok(())
        );
        assert_eq!(
            field(Params {
                split_percent: 9,
                ..d
            }),
            Err("split_percent")
        );
        assert_eq!(
            field(Params {
                split_percent: 91,
                ..d
            }),
            Err("split_percent")
        );
        assert_eq!(field(Params { gamma: 1.0, ..d }), Ok(()));
        assert_eq!(field(Params { gamma: 0.45, ..d }), Err("gamma"));
        assert_eq!(
            field(Params {
                gamma: f32::NAN,
                ..d
            }),
            Err("gamma")
        );
        assert_eq!(field(Params { gamma: 3.01, ..d }), Err("gamma"));
        // The first field out of range is the one reported.
        let both = Params {
            tile_size: 2,
            min_area_px: 0,
            ..d
        };
        assert_eq!(field(both), Err("tile_size"));
    }
}
