//! The calibration sheet's layout: its JSON text in; where every tag is on the sheet, in mm,
//! out (or an error that names the file and the field).

/// One tag of a sheet layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutTag {
    /// Dictionary ID.
    pub id: u16,
    /// Corners TL, TR, BR, BL on the sheet plane, mm.
    pub corners_mm: [[f64; 2]; 4],
}

impl LayoutTag {
    pub(super) fn center(&self) -> [f64; 2] {
        let c = &self.corners_mm;
        [
            (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4.0,
            (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4.0,
        ]
    }
}

/// Where the tags of a calibration sheet are.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Nominal side of the tags, mm.
    pub tag_mm: f64,
    /// Every tag.
    pub tags: Vec<LayoutTag>,
}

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
        /// The family it names.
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

impl Layout {
    /// The layout of a sheet printed by `traxbox tags calibration-sheet`.
    pub fn from_sheet(sheet: &trax_sim::calibration::CalibrationSheet) -> Layout {
        Layout {
            tag_mm: sheet.tag_mm,
            tags: sheet
                .tags
                .iter()
                .map(|t| LayoutTag {
                    id: t.id,
                    corners_mm: t.corners_mm(sheet.tag_mm),
                })
                .collect(),
        }
    }

    /// Parses `{"family", "tag_mm", "tags": [{"id", "corners_mm"}]}`; `file` names the source
    /// in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Layout, LayoutError> {
        let file = || file.to_string();
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|error| LayoutError::NotJson {
                file: file(),
                error,
            })?;
        if let Some(f) = v.get("family").and_then(|f| f.as_str()) {
            if f != trax_tracker::FAMILY {
                return Err(LayoutError::Family {
                    file: file(),
                    family: f.to_string(),
                });
            }
        }
        let tag_mm = v
            .get("tag_mm")
            .and_then(|t| t.as_f64())
            .filter(|t| t.is_finite() && *t > 0.0)
            .ok_or_else(|| LayoutError::TagSize { file: file() })?;
        let list = v
            .get("tags")
            .and_then(|t| t.as_array())
            .ok_or_else(|| LayoutError::NoTags { file: file() })?;
        let mut tags = Vec::with_capacity(list.len());
        for (k, t) in list.iter().enumerate() {
            let id = t
                .get("id")
                .and_then(|i| i.as_u64())
                .filter(|&i| (i as usize) < trax_tracker::DICTIONARY_LEN)
                .ok_or_else(|| LayoutError::TagId {
                    file: file(),
                    index: k,
                })?;
            let corners: Option<Vec<[f64; 2]>> = t
                .get("corners_mm")
                .and_then(|c| c.as_array())
                .filter(|c| c.len() == 4)
                .map(|c| {
                    c.iter()
                        .map(|p| {
                            let p = p.as_array()?;
                            let x = p.first()?.as_f64()?;
                            let y = p.get(1)?.as_f64()?;
                            (p.len() == 2 && x.is_finite() && y.is_finite()).then_some([x, y])
                        })
                        .collect()
                })
                .unwrap_or(None);
            let c = corners.ok_or_else(|| LayoutError::Corners {
                file: file(),
                index: k,
            })?;
            tags.push(LayoutTag {
                id: id as u16,
                corners_mm: [c[0], c[1], c[2], c[3]],
            });
        }
        if tags.len() < 4 {
            return Err(LayoutError::TooFewTags {
                file: file(),
                found: tags.len(),
            });
        }
        Ok(Layout { tag_mm, tags })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_json_errors_name_file_and_field() {
        let e = Layout::from_json("{", "s.json").unwrap_err();
        assert!(matches!(e, LayoutError::NotJson { .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with("s.json: not a sheet layout (JSON: "),
            "{e}"
        );
        let e = Layout::from_json(r#"{"family": "tag36h11", "tag_mm": 30}"#, "s.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.json: family \"tag36h11\" is not \"trax9\": the tracker only reads trax9 tags"
        );
        let sq = "[[0,0],[30,0],[30,30],[0,30]]";
        let text = format!(
            r#"{{"tag_mm": 30, "tags": [{{"id": 1, "corners_mm": {sq}}}, {{"id": 13, "corners_mm": {sq}}}]}}"#
        );
        let e = Layout::from_json(&text, "s.json").unwrap_err();
        assert!(matches!(e, LayoutError::TagId { index: 1, .. }), "{e:?}");
        assert_eq!(e.to_string(), "s.json: tags[1].id must be a tag ID 0..=12");
        let text = format!(r#"{{"tag_mm": 30, "tags": [{{"id": 1, "corners_mm": {sq}}}]}}"#);
        let e = Layout::from_json(&text, "s.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.json: a calibration sheet needs at least 4 tags, the layout has 1"
        );
    }
}
