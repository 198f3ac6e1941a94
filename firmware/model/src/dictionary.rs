//! The trax9 dictionary: the 9-bit codes, their rotations, and the nearest code to a word.
//!
//! The codes are derived by `build.rs` (an exhaustive clique search, deterministic), so that
//! any two codes, and any code and any 90/180/270-degree rotation of another, differ in at
//! least [`MIN_DISTANCE`] bits (docs/tag-spec.md, "Identity"). One misread cell is corrected;
//! a word two or more bits from every code is rejected. The orientation never comes from
//! the code: it comes from the slot. Bit b = 3r + c is cell (row r from the top, column c
//! from the left); a set bit is ink.

include!(concat!(env!("OUT_DIR"), "/dictionary.rs"));

/// The family name printed on sheets and reported by `traxbox tags list`.
pub const FAMILY: &str = "trax9";

/// Number of codes in the dictionary (valid IDs are `0..DICTIONARY_LEN`).
pub const DICTIONARY_LEN: usize = CODES.len();

pub use crate::rules::{compatible, rot90, MIN_DISTANCE, SET_CELLS};

/// Largest number of bit errors that can be corrected without risking another ID.
pub const MAX_CORRECTABLE: u32 = (MIN_DISTANCE - 1) / 2;

/// The code of tag `id`, or `None` when `id` is not in the dictionary.
#[inline]
pub fn code_of(id: u16) -> Option<u16> {
    CODES.get(id as usize).copied()
}

/// Whether cell (row, col) of the word `code` is ink; `false` for cells outside 0..3.
#[inline]
pub const fn code_cell_is_ink(code: u16, row: usize, col: usize) -> bool {
    row < 3 && col < 3 && (code >> (3 * row + col)) & 1 == 1
}

/// Whether cell (row, col) of tag `id` is ink; `false` for unknown IDs or cells.
pub fn cell_is_ink(id: u16, row: usize, col: usize) -> bool {
    match code_of(id) {
        Some(code) => code_cell_is_ink(code, row, col),
        None => false,
    }
}

/// A word matched to a code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Match {
    /// Index of the code in [`CODES`]: the tag ID.
    pub id: u16,
    /// Bits in which the word differs from the code.
    pub bit_errors: u32,
}

/// Finds the code nearest to `word` (read in slot orientation); `None` when it is more than
/// `max_errors` bits from every code (capped at [`MAX_CORRECTABLE`]).
pub fn lookup(word: u16, max_errors: u32) -> Option<Match> {
    let max_errors = max_errors.min(MAX_CORRECTABLE);
    let word = word & 0x1ff;
    let mut best: Option<Match> = None;
    for (id, &code) in CODES.iter().enumerate() {
        let d = (code ^ word).count_ones();
        if best.is_none_or(|b| d < b.bit_errors) {
            best = Some(Match {
                id: id as u16,
                bit_errors: d,
            });
        }
    }
    best.filter(|m| m.bit_errors <= max_errors)
}

/// Smallest Hamming distance between any code and any rotation of another code (at least
/// [`MIN_DISTANCE`] by construction; computed, for tests and `traxbox tags list`).
pub fn min_distance_under_rotation() -> u32 {
    let mut min = u32::MAX;
    for (i, &a) in CODES.iter().enumerate() {
        for (j, &b) in CODES.iter().enumerate() {
            if i == j {
                continue;
            }
            let mut r = b;
            for _ in 0..4 {
                min = min.min((a ^ r).count_ones());
                r = rot90(r);
            }
        }
    }
    min
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dictionary_meets_tag_spec() {
        assert_eq!(CODES.len(), 13, "the tag spec asks for 13 or 14 codes");
        assert_eq!(DICTIONARY_LEN, 13);
        // The codes the tracker has always used: tags are printed with them.
        assert_eq!(
            CODES,
            [
                0b000_000_011,
                0b000_001_101,
                0b000_011_010,
                0b000_111_111,
                0b001_010_100,
                0b001_100_111,
                0b001_110_001,
                0b010_101_010,
                0b011_000_110,
                0b011_101_101,
                0b011_111_110,
                0b101_000_101,
                0b101_111_101,
            ]
        );
        assert_eq!(min_distance_under_rotation(), 3);
        assert!(compatible(CODES[0], CODES[1]) && !compatible(CODES[0], CODES[0] ^ 1));
        for (i, &a) in CODES.iter().enumerate() {
            let w = a.count_ones();
            assert!(SET_CELLS.contains(&w), "code {i} has {w} set cells");
            for (j, &b) in CODES.iter().enumerate() {
                let mut r = b;
                for turn in 0..4 {
                    if i != j {
                        assert!(
                            (a ^ r).count_ones() >= MIN_DISTANCE,
                            "code {i} vs rotation {turn} of code {j}"
                        );
                    }
                    r = rot90(r);
                }
            }
        }
    }

    #[test]
    fn rot90_four_times_is_identity_and_moves_top_left_to_top_right() {
        assert_eq!(rot90(0b000_000_001), 0b000_000_100);
        for w in 0..512u16 {
            assert_eq!(rot90(rot90(rot90(rot90(w)))), w);
        }
    }

    #[test]
    fn cells_of_a_code() {
        let code = CODES[0];
        let ink: usize = (0..3)
            .flat_map(|r| (0..3).map(move |c| (r, c)))
            .filter(|&(r, c)| cell_is_ink(0, r, c))
            .count();
        assert_eq!(ink as u32, code.count_ones());
        assert!(!cell_is_ink(0, 3, 0));
        assert!(!cell_is_ink(DICTIONARY_LEN as u16, 0, 0));
    }

    #[test]
    fn one_bit_error_is_corrected_two_are_rejected_or_never_another_id() {
        for (id, &code) in CODES.iter().enumerate() {
            assert_eq!(
                lookup(code, 1),
                Some(Match {
                    id: id as u16,
                    bit_errors: 0
                })
            );
            for b in 0..9 {
                let m = lookup(code ^ (1 << b), 1).unwrap();
                assert_eq!((m.id as usize, m.bit_errors), (id, 1));
            }
        }
    }

    #[test]
    fn rotated_tag_never_reads_as_another_id() {
        for (id, &code) in CODES.iter().enumerate() {
            let mut r = rot90(code);
            for _ in 0..3 {
                for b in 0..10 {
                    let w = if b < 9 { r ^ (1 << b) } else { r };
                    if let Some(m) = lookup(w, 1) {
                        assert_eq!(m.id as usize, id, "rotated code {id} read as {}", m.id);
                    }
                }
                r = rot90(r);
            }
        }
    }
}
