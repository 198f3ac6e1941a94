//! `[tags]`: which tag IDs play which role, and the printed tag size.

use serde::{Deserialize, Serialize};
use trax_model::BoardIds;

use crate::check::Checker;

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
    /// The printed game set: `trax_model`'s default board IDs and tag size, start 3, tracks
    /// 4..=12.
    fn default() -> Self {
        let board = BoardIds::default();
        Tags {
            tag_mm: f64::from(trax_model::tag::SPEC_SIDE_MM),
            board_ul: board.board_ul,
            board_ur: board.board_ur,
            board_lr: board.board_lr,
            start: 3,
            track: (4..=12).collect(),
        }
    }
}

/// Largest tag ID a profile may name (9-bit codes); the daemon checks its own dictionary.
pub const MAX_TAG_ID: u16 = 511;

impl Tags {
    /// The three board roles as the one type every side uses ([`trax_model::BoardIds`]).
    pub fn board_ids(&self) -> BoardIds {
        BoardIds {
            board_ul: self.board_ul,
            board_ur: self.board_ur,
            board_lr: self.board_lr,
        }
    }

    /// Reports every out-of-range or clashing `[tags]` value to `c`.
    pub(crate) fn check(&self, c: &mut Checker) {
        c.range(
            "tags.tag_mm",
            self.tag_mm,
            &(5.0..=500.0),
            "the printed outer square side, 5..=500 mm",
        );
        let roles = [
            ("tags.board_ul", self.board_ul),
            ("tags.board_ur", self.board_ur),
            ("tags.board_lr", self.board_lr),
            ("tags.start", self.start),
        ];
        for (n, (key, id)) in roles.iter().enumerate() {
            c.range(key, *id, &(0..=MAX_TAG_ID), "a tag ID 0..=511");
            if let Some((other, _)) = roles[..n].iter().find(|(_, o)| o == id) {
                c.check(
                    key,
                    &id.to_string(),
                    false,
                    &format!("an ID other than {other}'s: each role needs its own tag"),
                );
            }
            if self.track.contains(id) {
                c.check(
                    "tags.track",
                    &format!("{:?}", self.track),
                    false,
                    &format!("track IDs without {id}, which is already {key}"),
                );
            }
        }
        c.check(
            "tags.track",
            &format!("{:?}", self.track),
            !self.track.is_empty() && self.track.iter().all(|&i| i <= MAX_TAG_ID),
            "a non-empty list of tag IDs 0..=511",
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_roles_are_the_models_board_ids() {
        let t = Tags::default();
        assert_eq!(t.board_ids(), BoardIds::default());
        assert_eq!((t.tag_mm, t.start), (50.0, 3));
    }
}
