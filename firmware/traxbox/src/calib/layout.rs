//! The calibration sheet's layout: its JSON text in; the checked [`Layout`] (every tag's ID
//! and corners on the sheet, mm) out, or an error that names the file and the field.
//!
//! The format is [`trax_model::layout::Layout`], the one type the simulator also writes the
//! sheet's layout with (`traxbox tags calibration-sheet --json`); this module only adds what
//! a calibration needs of it: trax9 tags, a positive size, IDs in the dictionary, 4 tags or
//! more.

use serde::Deserialize;
pub use trax_model::layout::{Layout, LayoutTag};

/// Why a sheet layout file cannot be used; each message names the file and what it must hold.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// The text is not JSON.
    #[error("{file}: not a sheet layout (JSON: {error}); write one with `traxbox tags calibration-sheet --json`")]
    NotJson {
        /// The file's name as given.
        file: String,
        /// What the parser said.
        error: serde_json::Error,
    },
    /// The layout is of another tag family.
    #[error(
        "{file}: family {family:?} is not {:?}: the tracker only reads {} tags",
        trax_tracker::FAMILY,
        trax_tracker::FAMILY
    )]
    Family {
        /// The file's name as given.
        file: String,
        /// The family it names (its JSON text when that is not a string).
        family: String,
    },
    /// `tag_mm` is missing or not a positive number.
    #[error("{file}: \"tag_mm\" must be a positive number of mm")]
    TagSize {
        /// The file's name as given.
        file: String,
    },
    /// `tags` is missing or not a list.
    #[error("{file}: \"tags\" must be a list of {{\"id\", \"corners_mm\"}}")]
    NoTags {
        /// The file's name as given.
        file: String,
    },
    /// A tag's `id` is missing or not in the dictionary.
    #[error("{file}: tags[{index}].id must be a tag ID 0..={}", trax_tracker::DICTIONARY_LEN - 1)]
    TagId {
        /// The file's name as given.
        file: String,
        /// The tag's place in the list.
        index: usize,
    },
    /// A tag's `corners_mm` is not four finite `[x, y]` pairs.
    #[error("{file}: tags[{index}].corners_mm must be four [x, y] pairs in mm (TL, TR, BR, BL)")]
    Corners {
        /// The file's name as given.
        file: String,
        /// The tag's place in the list.
        index: usize,
    },
    /// Fewer than 4 tags: too few for a homography per view.
    #[error("{file}: a calibration sheet needs at least 4 tags, the layout has {found}")]
    TooFewTags {
        /// The file's name as given.
        file: String,
        /// Tags in the layout.
        found: usize,
    },
}

/// Reads a sheet layout, `{"family", "tag_mm", "tags": [{"corners_mm", "id"}]}` (a missing
/// `family` reads as trax9); `file` names the source in errors.
pub fn parse_layout(text: &str, file: &str) -> Result<Layout, LayoutError> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|error| LayoutError::NotJson {
            file: file.to_string(),
            error,
        })?;
    match Layout::deserialize(&value) {
        Ok(layout) => check(layout, file),
        Err(error) => Err(misfit(&value, file).unwrap_or(LayoutError::NotJson {
            file: file.to_string(),
            error,
        })),
    }
}

/// `layout` if a calibration can use it: of trax9 tags, of a positive size, with dictionary
/// IDs and finite corners, at least 4 tags.
fn check(layout: Layout, file: &str) -> Result<Layout, LayoutError> {
    let file = || file.to_string();
    if layout.family != trax_tracker::FAMILY {
        return Err(LayoutError::Family {
            file: file(),
            family: layout.family,
        });
    }
    if !(layout.tag_mm.is_finite() && layout.tag_mm > 0.0) {
        return Err(LayoutError::TagSize { file: file() });
    }
    for (index, t) in layout.tags.iter().enumerate() {
        if t.id as usize >= trax_tracker::DICTIONARY_LEN {
            return Err(LayoutError::TagId {
                file: file(),
                index,
            });
        }
        if !t.corners_mm.iter().flatten().all(|c| c.is_finite()) {
            return Err(LayoutError::Corners {
                file: file(),
                index,
            });
        }
    }
    if layout.tags.len() < 4 {
        return Err(LayoutError::TooFewTags {
            file: file(),
            found: layout.tags.len(),
        });
    }
    Ok(layout)
}

/// For JSON that is not of the layout's type: the first field that is wrong, in the order
/// family (another family also counts), tag_mm, tags, then each tag's id and corners_mm.
fn misfit(value: &serde_json::Value, file: &str) -> Option<LayoutError> {
    let file = || file.to_string();
    if let Some(f) = value.get("family") {
        if f.as_str() != Some(trax_tracker::FAMILY) {
            let family = f.as_str().map_or_else(|| f.to_string(), str::to_string);
            return Some(LayoutError::Family {
                file: file(),
                family,
            });
        }
    }
    if value.get("tag_mm").and_then(|t| t.as_f64()).is_none() {
        return Some(LayoutError::TagSize { file: file() });
    }
    let Some(tags) = value.get("tags").and_then(|t| t.as_array()) else {
        return Some(LayoutError::NoTags { file: file() });
    };
    for (index, t) in tags.iter().enumerate() {
        if t.get("id").and_then(|i| u16::deserialize(i).ok()).is_none() {
            return Some(LayoutError::TagId {
                file: file(),
                index,
            });
        }
        if LayoutTag::deserialize(t).is_err() {
            return Some(LayoutError::Corners {
                file: file(),
                index,
            });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_json_errors_name_file_and_field() {
        let e = parse_layout("{", "s.json").unwrap_err();
        assert!(matches!(e, LayoutError::NotJson { .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with("s.json: not a sheet layout (JSON: "),
            "{e}"
        );
        let e = parse_layout(r#"{"family": "tag36h11", "tag_mm": 30}"#, "s.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.json: family \"tag36h11\" is not \"trax9\": the tracker only reads trax9 tags"
        );
        let sq = "[[0,0],[30,0],[30,30],[0,30]]";
        let text = format!(
            r#"{{"tag_mm": 30, "tags": [{{"id": 1, "corners_mm": {sq}}}, {{"id": 13, "corners_mm": {sq}}}]}}"#
        );
        let e = parse_layout(&text, "s.json").unwrap_err();
        assert!(matches!(e, LayoutError::TagId { index: 1, .. }), "{e:?}");
        assert_eq!(e.to_string(), "s.json: tags[1].id must be a tag ID 0..=12");
        let text = format!(r#"{{"tag_mm": 30, "tags": [{{"id": 1, "corners_mm": {sq}}}]}}"#);
        let e = parse_layout(&text, "s.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.json: a calibration sheet needs at least 4 tags, the layout has 1"
        );
    }

    #[test]
    fn fields_of_the_wrong_type_are_named() {
        let sq = "[[0,0],[30,0],[30,30],[0,30]]";
        let tag = format!(r#"{{"id": 1, "corners_mm": {sq}}}"#);
        let cases = [
            (
                r#"{"tag_mm": "thirty", "tags": []}"#.to_string(),
                "\"tag_mm\" must be a positive number of mm",
            ),
            (
                r#"{"tag_mm": -30, "tags": []}"#.to_string(),
                "\"tag_mm\" must be a positive number of mm",
            ),
            (
                r#"{"tag_mm": 30}"#.to_string(),
                "\"tags\" must be a list of {\"id\", \"corners_mm\"}",
            ),
            (
                format!(r#"{{"tag_mm": 30, "tags": [{tag}, {{"id": "2", "corners_mm": {sq}}}]}}"#),
                "tags[1].id must be a tag ID 0..=12",
            ),
            (
                format!(
                    r#"{{"tag_mm": 30, "tags": [{tag}, {tag}, {{"id": 2, "corners_mm": [[0,0],[30,0],[30,30]]}}]}}"#
                ),
                "tags[2].corners_mm must be four [x, y] pairs in mm (TL, TR, BR, BL)",
            ),
            (
                r#"{"tag_mm": 30, "tags": [{"id": 2, "corners_mm": [[0,0,0],[30,0],[30,30],[0,30]]}]}"#
                    .to_string(),
                "tags[0].corners_mm must be four [x, y] pairs in mm (TL, TR, BR, BL)",
            ),
            (
                format!(r#"{{"family": 9, "tag_mm": 30, "tags": [{tag}]}}"#),
                "family \"9\" is not \"trax9\"",
            ),
        ];
        for (text, want) in cases {
            let e = parse_layout(&text, "s.json").unwrap_err();
            assert!(
                e.to_string().starts_with(&format!("s.json: {want}")),
                "{text}: {e}"
            );
        }
    }

    #[cfg(feature = "sim")]
    #[test]
    fn a_sheets_layout_reads_back_as_itself() {
        use trax_sim::calibration::{CalibrationSheet, Paper};
        let layout = CalibrationSheet::new(Paper::A4).layout();
        let text = serde_json::to_string(&layout).expect("serialises");
        assert_eq!(parse_layout(&text, "a4.json").expect("reads"), layout);
        // Without "family" the layout reads as trax9.
        let bare = text.replacen(r#""family":"trax9","#, "", 1);
        assert_ne!(bare, text);
        assert_eq!(parse_layout(&bare, "a4.json").expect("reads"), layout);
    }
}
