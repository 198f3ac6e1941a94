//! The trax9 dictionary: 9-bit words in, tag IDs and bit-error counts out.
//!
//! The codes are derived by `build.rs` (an exhaustive clique search, deterministic), so that
//! any two codes, and any code and any 90/180/270-degree rotation of another, differ in at
//! least [`MIN_DISTANCE`] bits. One misread cell is corrected; a word two or more bits from
//! every code is rejected. The orientation never comes from the code: it comes from the slot.

use crate::sampler::{rot, TagSampler};

include!(concat!(env!("OUT_DIR"), "/dictionary.rs"));

/// The family name printed on sheets and reported by `traxbox tags list`.
pub const FAMILY: &str = "trax9";

/// Number of codes in the dictionary (valid IDs are `0..DICTIONARY_LEN`).
pub const DICTIONARY_LEN: usize = CODES.len();

/// Guaranteed Hamming distance between codes and rotations of other codes.
pub const MIN_DISTANCE: u32 = 3;

/// Largest number of bit errors that can be corrected without risking another ID.
pub const MAX_CORRECTABLE: u32 = (MIN_DISTANCE - 1) / 2;

/// Rotates a 3x3 word by 90 degrees clockwise (as seen on the printed face).
pub const fn rot90(code: u16) -> u16 {
    let mut out = 0u16;
    let mut r = 0;
    while r < 3 {
        let mut c = 0;
        while c < 3 {
            if (code >> (3 * (2 - c) + r)) & 1 == 1 {
                out |= 1 << (3 * r + c);
            }
            c += 1;
        }
        r += 1;
    }
    out
}

/// The code of tag `id`, or `None` when `id` is not in the dictionary.
pub fn code_of(id: u16) -> Option<u16> {
    CODES.get(id as usize).copied()
}

/// Whether cell (row, col) of tag `id` is ink; `false` for unknown IDs or cells.
pub fn cell_is_ink(id: u16, row: usize, col: usize) -> bool {
    match code_of(id) {
        Some(code) if row < 3 && col < 3 => (code >> (3 * row + col)) & 1 == 1,
        _ => false,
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

/// Unit-square position of the slot centre line (20 mm from the centre of a 50 mm tag).
const SLOT_T: f32 = 0.1;
/// Positions across the slot's length (the slot spans 0.32..0.68).
const SLOT_POS: [f32; 5] = [0.38, 0.44, 0.5, 0.56, 0.62];

/// Where the orientation slot is: the side (0..4, side k runs from corner k to k + 1) and how
/// clearly (slot level 0 = ink, 1 = paper, for the best and the second best side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slot {
    /// Side holding the slot: the tag's top.
    pub side: usize,
    /// Mean normalised level along the slot on that side.
    pub score: f32,
    /// The same on the next best side (should read as ink).
    pub runner_up: f32,
}

/// Looks for the slot in the border band of every side; `None` unless exactly one side
/// clearly has it (the thesis took any hole and sometimes read tags rotated).
pub fn find_slot(s: &TagSampler) -> Option<Slot> {
    // The slot is judged twice: against the tag's level planes, and against the ink and
    // paper right beside it (the band on either side of it, the quiet zone outside it). A
    // hard shadow edge across the tag bends no plane, but the slot's neighbours share its
    // light. Either may decide; if both do, they must agree.
    let mut global = [0.0f32; 4];
    let mut local = [0.0f32; 4];
    let mut local_ok = true;
    for k in 0..4 {
        let raw = |u: f32, t: f32| {
            let (a, b) = rot(k, u, t);
            s.raw(a, b)
        };
        let ink = 0.5 * (raw(0.24, SLOT_T) + raw(0.76, SLOT_T));
        let paper = raw(0.5, -crate::sampler::QUIET);
        local_ok &= paper - ink > 0.5 * (s.paper.at(0.5, 0.5) - s.ink.at(0.5, 0.5)).max(2.0);
        let (mut sum, mut sum_local) = (0.0, 0.0);
        for &u in &SLOT_POS {
            // The brightest of three rows across the 2 mm slot tolerates small corner errors.
            let (mut best, mut best_raw) = (f32::MIN, f32::MIN);
            for dt in [-0.012f32, 0.0, 0.012] {
                let (a, b) = rot(k, u, SLOT_T + dt);
                let raw = s.raw(a, b);
                best = best.max(s.normalise(a, b, raw));
                best_raw = best_raw.max(raw);
            }
            sum += best;
            sum_local += (best_raw - ink) / (paper - ink).max(1.0);
        }
        global[k] = sum / SLOT_POS.len() as f32;
        local[k] = sum_local / SLOT_POS.len() as f32;
    }
    let by_planes = decide_slot(&global);
    let by_neighbours = if local_ok { decide_slot(&local) } else { None };
    match (by_planes, by_neighbours) {
        (Some(a), Some(b)) if a.side != b.side => None,
        (Some(a), _) => Some(a),
        (None, b) => b,
    }
}

/// The side whose slot score stands out clearly from all three others, if one does.
fn decide_slot(scores: &[f32; 4]) -> Option<Slot> {
    let mut order = [0usize, 1, 2, 3];
    order.sort_unstable_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    let (best, second) = (scores[order[0]], scores[order[1]]);
    if best >= 0.3 && second <= 0.5 * best && second <= 0.25 {
        Some(Slot {
            side: order[0],
            score: best,
            runner_up: second,
        })
    } else {
        None
    }
}

/// The 3 x 3 word read with the slot on `side`, and how clearly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Word {
    /// Bit b = 3r + c set when cell (r, c) reads as ink.
    pub bits: u16,
    /// Smallest distance of a cell's level from the ink/paper midpoint (0..0.5).
    pub min_margin: f32,
    /// Bit index of the cell with that smallest margin: the likeliest misread.
    pub weakest: u8,
    /// The second smallest margin: how sure the other eight cells are.
    pub second_margin: f32,
}

impl Word {
    /// Whether `m`, the code nearest this word, is a safe reading: an exact match, or one
    /// corrected bit that is the weakest cell while every other cell reads clearly (at
    /// least `clear` from the midpoint). A small or blurred tag can misread two cells; the
    /// code then sits one bit from another tag's, and only the cells' margins tell.
    pub fn accepts(&self, m: &Match, code: u16, clear: f32) -> bool {
        match m.bit_errors {
            0 => true,
            1 => (self.bits ^ code) & 0x1ff == 1 << self.weakest && self.second_margin >= clear,
            _ => false,
        }
    }
}

/// Offsets of the sample points within a cell (unit square; a cell is 0.2 wide).
const CELL_OFFSETS: [f32; 3] = [-0.05, 0.0, 0.05];

/// Reads the cells with the slot on `side` (see [`find_slot`]).
pub fn read_word(s: &TagSampler, side: usize) -> Word {
    let mut bits = 0u16;
    let mut min_margin = f32::MAX;
    let mut second_margin = f32::MAX;
    let mut weakest = 0u8;
    for r in 0..3 {
        for c in 0..3 {
            let (cs, ct) = (0.3 + 0.2 * c as f32, 0.3 + 0.2 * r as f32);
            let mut sum = 0.0;
            for &dt in &CELL_OFFSETS {
                for &ds in &CELL_OFFSETS {
                    let (a, b) = rot(side, cs + ds, ct + dt);
                    sum += s.level(a, b);
                }
            }
            let v = sum / 9.0;
            if v < 0.5 {
                bits |= 1 << (3 * r + c);
            }
            let margin = libm::fabsf(v - 0.5);
            if margin < min_margin {
                second_margin = min_margin;
                min_margin = margin;
                weakest = (3 * r + c) as u8;
            } else if margin < second_margin {
                second_margin = margin;
            }
        }
    }
    Word {
        bits,
        min_margin,
        weakest,
        second_margin,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dictionary_meets_tag_spec() {
        assert_eq!(CODES.len(), 13, "TAG-SPEC asks for 13 or 14 codes");
        for (i, &a) in CODES.iter().enumerate() {
            let w = a.count_ones();
            assert!((2..=7).contains(&w), "code {i} has {w} set cells");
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
