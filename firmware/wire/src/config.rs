//! Tracker parameters as carried by `SetConfig`/`Config`: plain integers with checked ranges,
//! and the one definition of those parameters' ranges.
//!
//! The wire crate does not depend on the tracker, so the daemon maps [`Config`] to and from
//! `trax_tracker::params::Params` (field for field; `max_area_permille / 1000` is
//! `max_area_frac`). Ranges are checked on encode and on decode, so a board never applies
//! a value the spec does not allow.
//!
//! The range constants below are the only place these ranges are written: the tracker's
//! `Params::validate`, this [`Config::validate`] and board-config's `[tracker]` checks all
//! test against them, so a value one side accepts the others accept too. The wire is the
//! lowest crate the three share (it cannot depend on the tracker, being shared with the
//! host). Ranges of tracker parameters that neither a profile nor a `Config` sets stay in
//! the tracker (`trax_tracker::params`).

use core::ops::RangeInclusive;
use serde::{Deserialize, Serialize};

use crate::ConfigError;

/// `threshold` value for Wellner's running-average threshold.
pub const THRESHOLD_WELLNER: u8 = 0;
/// `threshold` value for the per-tile min/max threshold.
pub const THRESHOLD_TILES: u8 = 1;
/// Allowed `wellner_window` in pixels.
pub const WELLNER_WINDOW: RangeInclusive<u16> = 8..=2048;
/// Allowed `wellner_percent`.
pub const WELLNER_PERCENT: RangeInclusive<u8> = 0..=50;
/// Allowed `tile_size` in pixels.
pub const TILE_SIZE: RangeInclusive<u16> = 4..=64;
/// Allowed `min_contrast` in grey levels.
pub const MIN_CONTRAST: RangeInclusive<u8> = 0..=128;
/// Allowed `min_contrast_percent` (the tracker's tile threshold; a profile sets it, a
/// `Config` does not carry it).
pub const MIN_CONTRAST_PERCENT: RangeInclusive<u8> = 0..=90;
/// Allowed `min_area_px` in pixels.
pub const MIN_AREA_PX: RangeInclusive<u32> = 16..=1_000_000;
/// Allowed `max_area_permille` (thousandths of the frame area).
pub const MAX_AREA_PERMILLE: RangeInclusive<u16> = 1..=1000;
/// Allowed `max_area_frac` (the tracker's and a profile's fraction of the frame area):
/// [`MAX_AREA_PERMILLE`] in thousandths, so every accepted fraction has a `Config` value.
pub const MAX_AREA_FRAC: RangeInclusive<f32> =
    (*MAX_AREA_PERMILLE.start() as f32 / 1000.0)..=(*MAX_AREA_PERMILLE.end() as f32 / 1000.0);
/// Allowed `max_bit_errors` (the trax9 dictionary corrects at most one).
pub const MAX_BIT_ERRORS: RangeInclusive<u8> = 0..=1;
/// Allowed `min_tag_contrast` in grey levels.
pub const MIN_TAG_CONTRAST: RangeInclusive<u8> = 0..=128;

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
    /// The spec's example values (the golden bytes of `SetConfig` in tests/golden.rs): the
    /// tracker's defaults, except `min_area_px` 300 where the tracker's default is 150.
    fn default() -> Self {
        Config {
            threshold: THRESHOLD_TILES,
            wellner_window: 160,
            wellner_percent: 15,
            tile_size: 8,
            min_contrast: 12,
            min_area_px: 300,
            max_area_permille: 500,
            max_bit_errors: 1,
            min_tag_contrast: 10,
            refine_edges: true,
        }
    }
}

impl Config {
    /// Checks every field against its range; the first field out of range is the error.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.threshold > THRESHOLD_TILES {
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
