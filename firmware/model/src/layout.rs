//! The calibration sheet's layout: which tag lies where on the printed page, as the JSON
//! that `traxbox tags calibration-sheet --json` prints and `traxbox calibrate --sheet` reads.
//!
//! One type for both ends, so the format is written down once: the simulator builds it from
//! its sheet and serialises it, the calibration deserialises and checks it. Outside tools
//! read the same text, so its shape is fixed:
//! `{"family":"trax9","tag_mm":30.0,"tags":[{"corners_mm":[[x,y],[x,y],[x,y],[x,y]],"id":0},...]}`.
//! Behind the `layout` feature (serde with alloc), so the crate's default build has neither.

use alloc::string::String;
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// Where the tags of a calibration sheet are. Fields in the order of the JSON text
/// (alphabetical, as a `serde_json::Value` of it orders them), so both print alike.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Layout {
    /// Tag family the sheet is printed in, [`crate::FAMILY`]; a file without it reads as that.
    #[serde(default = "family")]
    pub family: String,
    /// Nominal side of every tag's outer square, mm.
    pub tag_mm: f64,
    /// Every tag, in the order the sheet lists them (row by row).
    pub tags: Vec<LayoutTag>,
}

/// One tag of a sheet layout: `{"corners_mm": [[x, y]; 4], "id": n}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LayoutTag {
    /// Corners TL, TR, BR, BL of its outer square in the sheet frame, mm: origin at the
    /// page's top-left corner, x to the right, y down the page.
    pub corners_mm: [[f64; 2]; 4],
    /// Dictionary ID.
    pub id: u16,
}

/// The family a layout without `"family"` is of.
fn family() -> String {
    String::from(crate::FAMILY)
}
