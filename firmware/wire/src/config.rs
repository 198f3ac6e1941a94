//! Tracker parameters as carried by `SetConfig`/`Config`: plain integers with checked ranges.
//!
//! The wire crate does not depend on the tracker, so the daemon maps [`Config`] to and from
//! `trax_tracker::params::Params` (field for field; `max_area_permille / 1000` is
//! `max_area_frac`). Ranges are checked on encode and on decode, so a board never applies
//! a value the spec does not allow. The ranges, defaults and threshold codes are those of
//! [`trax_model::params`], their one definition, re-exported here.

use serde::{Deserialize, Serialize};
use trax_model::params::{self as shared, ThresholdMethod};

pub use trax_model::params::{
    MAX_AREA_FRAC, MAX_AREA_PERMILLE, MAX_BIT_ERRORS, MIN_AREA_PX, MIN_CONTRAST,
    MIN_CONTRAST_PERCENT, MIN_TAG_CONTRAST, TILE_SIZE, WELLNER_PERCENT, WELLNER_WINDOW,
};

use crate::ConfigError;

/// `threshold` value for Wellner's running-average threshold.
pub const THRESHOLD_WELLNER: u8 = ThresholdMethod::Wellner.wire_code();
/// `threshold` value for the per-tile min/max threshold.
pub const THRESHOLD_TILES: u8 = ThresholdMethod::Tiles.wire_code();

/// The tracker's tunable parameters; each field's unit and range is in docs/wire.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Config {
    /// [`THRESHOLD_WELLNER`] or [`THRESHOLD_TILES`].
    pub threshold: u8,
    /// Wellner running-average length in pixels.
    pub wellner_window: u16,
    /// Wellner: ink when darker than `100 - wellner_percent` % of the average.
    pub wellner_percent: u8,
    /// Tile side in pixels for the tile threshold.
    pub tile_size: u16,
    /// Local min-max contrast below which pixels are left out, grey levels.
    pub min_contrast: u8,
    /// Smallest quad area accepted as a tag, pixels.
    pub min_area_px: u32,
    /// Largest quad area, thousandths of the frame area.
    pub max_area_permille: u16,
    /// Bit errors corrected when reading a code.
    pub max_bit_errors: u8,
    /// Smallest white-black difference inside a tag, grey levels.
    pub min_tag_contrast: u8,
    /// Refine corners from fitted edge lines.
    pub refine_edges: bool,
}

impl Default for Config {
    /// The tracker's defaults ([`trax_model::params`]).
    fn default() -> Self {
        Config {
            threshold: shared::DEFAULT_THRESHOLD.wire_code(),
            wellner_window: shared::DEFAULT_WELLNER_WINDOW,
            wellner_percent: shared::DEFAULT_WELLNER_PERCENT,
            tile_size: shared::DEFAULT_TILE_SIZE,
            min_contrast: shared::DEFAULT_MIN_CONTRAST,
            min_area_px: shared::DEFAULT_MIN_AREA_PX,
            max_area_permille: shared::DEFAULT_MAX_AREA_PERMILLE,
            max_bit_errors: shared::DEFAULT_MAX_BIT_ERRORS,
            min_tag_contrast: shared::DEFAULT_MIN_TAG_CONTRAST,
            refine_edges: shared::DEFAULT_REFINE_EDGES,
        }
    }
}

impl Config {
    /// Checks every field against its range; the first field out of range is the error.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if ThresholdMethod::from_wire_code(self.threshold).is_none() {
            return Err(ConfigError::ThresholdMethod);
        }
        if !WELLNER_WINDOW.contains(&self.wellner_window) {
            return Err(ConfigError::WellnerWindow);
        }
        if !WELLNER_PERCENT.contains(&self.wellner_percent) {
            return Err(ConfigError::WellnerPercent);
        }
        if !TILE_SIZE.contains(&self.tile_size) {
            return Err(ConfigError::TileSize);
        }
        if !MIN_CONTRAST.contains(&self.min_contrast) {
            return Err(ConfigError::MinContrast);
        }
        if !MIN_AREA_PX.contains(&self.min_area_px) {
            return Err(ConfigError::MinArea);
        }
        if !MAX_AREA_PERMILLE.contains(&self.max_area_permille) {
            return Err(ConfigError::MaxArea);
        }
        if !MAX_BIT_ERRORS.contains(&self.max_bit_errors) {
            return Err(ConfigError::MaxBitErrors);
        }
        if !MIN_TAG_CONTRAST.contains(&self.min_tag_contrast) {
            return Err(ConfigError::MinTagContrast);
        }
        Ok(())
    }
}
