//! The tracker parameters that a profile, the wire's `Config` and the tracker all handle: the
//! threshold methods, each parameter's allowed range and its default.
//!
//! These are the only definitions: the tracker's `Params::validate`, the wire's
//! `Config::validate` and board-config's `[tracker]` checks all test against the ranges
//! here, so a value one side accepts the others accept too, and `Params::default` and
//! `Config::default` take their values from the defaults here. Parameters that neither a
//! profile nor a `Config` sets (the tile spread, the split point, smoothing, gamma) keep
//! their ranges and defaults in the tracker.

use core::ops::RangeInclusive;

/// Which adaptive threshold turns the grey frame into ink/paper bits. The discriminant is
/// the value a wire `Config` carries ([`ThresholdMethod::wire_code`]); a profile names it
/// in snake case (`"tiles"`, `"wellner"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
#[repr(u8)]
pub enum ThresholdMethod {
    /// Wellner's running average along the row, averaged with the row above (DigitalDesk,
    /// CyberCode). Cheap; struggles at hard shadow edges and hot spots.
    Wellner = 0,
    /// Per-tile local minimum and maximum (as AprilTag 3), pixels below `min_contrast` left out.
    /// Robust to dark backgrounds, hot spots, shadow edges and gradients.
    Tiles = 1,
}

impl ThresholdMethod {
    /// The value of this method in a wire `Config`'s `threshold` field.
    pub const fn wire_code(self) -> u8 {
        self as u8
    }

    /// The method a wire `threshold` value names; `None` for a value no method has.
    pub const fn from_wire_code(code: u8) -> Option<ThresholdMethod> {
        match code {
            0 => Some(ThresholdMethod::Wellner),
            1 => Some(ThresholdMethod::Tiles),
            _ => None,
        }
    }

    /// The method's name in a profile (`"wellner"` or `"tiles"`).
    pub const fn name(self) -> &'static str {
        match self {
            ThresholdMethod::Wellner => "wellner",
            ThresholdMethod::Tiles => "tiles",
        }
    }
}

/// Allowed `wellner_window` in pixels.
pub const WELLNER_WINDOW: RangeInclusive<u16> = 8..=2048;
/// Allowed `wellner_percent`.
pub const WELLNER_PERCENT: RangeInclusive<u8> = 0..=50;
/// Allowed `tile_size` in pixels: the threshold's per-tile buffers are sized for the
/// smallest, so a new tile size never needs more memory.
pub const TILE_SIZE: RangeInclusive<u16> = 4..=64;
/// Allowed `min_contrast` in grey levels.
pub const MIN_CONTRAST: RangeInclusive<u8> = 0..=128;
/// Allowed `min_contrast_percent` (the tile threshold's; a profile sets it, a `Config` does
/// not carry it).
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

/// Default threshold method: the tiles, measured better in every lighting scenario.
pub const DEFAULT_THRESHOLD: ThresholdMethod = ThresholdMethod::Tiles;
/// Default `wellner_window`: a quarter of a 640-pixel row (tags are large dark areas).
pub const DEFAULT_WELLNER_WINDOW: u16 = 160;
/// Default `wellner_percent`.
pub const DEFAULT_WELLNER_PERCENT: u8 = 15;
/// Default `tile_size` in pixels.
pub const DEFAULT_TILE_SIZE: u16 = 8;
/// Default `min_contrast` in grey levels.
pub const DEFAULT_MIN_CONTRAST: u8 = 12;
/// Default `min_contrast_percent`.
pub const DEFAULT_MIN_CONTRAST_PERCENT: u8 = 35;
/// Default `min_area_px`: keeps tags of about 12 px a side.
pub const DEFAULT_MIN_AREA_PX: u32 = 150;
/// Default `max_area_permille`: half the frame.
pub const DEFAULT_MAX_AREA_PERMILLE: u16 = 500;
/// Default `max_bit_errors`.
pub const DEFAULT_MAX_BIT_ERRORS: u8 = 1;
/// Default `min_tag_contrast` in grey levels.
pub const DEFAULT_MIN_TAG_CONTRAST: u8 = 10;
/// Default `refine_edges`: sub-pixel corners from fitted edge lines.
pub const DEFAULT_REFINE_EDGES: bool = true;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_codes_and_names_round_trip() {
        for m in [ThresholdMethod::Wellner, ThresholdMethod::Tiles] {
            assert_eq!(ThresholdMethod::from_wire_code(m.wire_code()), Some(m));
        }
        assert_eq!(ThresholdMethod::from_wire_code(2), None);
        assert_eq!(
            (
                ThresholdMethod::Wellner.wire_code(),
                ThresholdMethod::Tiles.wire_code()
            ),
            (0, 1)
        );
        assert_eq!(ThresholdMethod::Tiles.name(), "tiles");
    }

    #[test]
    fn defaults_lie_in_their_ranges() {
        assert!(WELLNER_WINDOW.contains(&DEFAULT_WELLNER_WINDOW));
        assert!(WELLNER_PERCENT.contains(&DEFAULT_WELLNER_PERCENT));
        assert!(TILE_SIZE.contains(&DEFAULT_TILE_SIZE));
        assert!(MIN_CONTRAST.contains(&DEFAULT_MIN_CONTRAST));
        assert!(MIN_CONTRAST_PERCENT.contains(&DEFAULT_MIN_CONTRAST_PERCENT));
        assert!(MIN_AREA_PX.contains(&DEFAULT_MIN_AREA_PX));
        assert!(MAX_AREA_PERMILLE.contains(&DEFAULT_MAX_AREA_PERMILLE));
        assert!(MAX_BIT_ERRORS.contains(&DEFAULT_MAX_BIT_ERRORS));
        assert!(MIN_TAG_CONTRAST.contains(&DEFAULT_MIN_TAG_CONTRAST));
    }
}
