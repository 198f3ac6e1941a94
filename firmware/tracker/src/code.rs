//! Reading a tag's code: sampled grey levels in; the orientation slot, the 3x3 word and its
//! tag ID out.
//!
//! The dictionary itself (codes, rotations, nearest-code lookup) and the tag geometry are
//! `trax_model`'s, re-exported here: any two codes, and any code and any 90/180/270-degree
//! rotation of another, differ in at least [`MIN_DISTANCE`] bits, so one misread cell is
//! corrected and a word two or more bits from every code is rejected.
//! The orientation never comes from the code: it comes from the slot.

use crate::sampler::{rot, TagSampler};
use trax_model::tag::{UNIT_CELL, UNIT_FIRST_CELL, UNIT_SLOT_T};

pub use trax_model::dictionary::{
    cell_is_ink, code_of, lookup, rot90, Match, CODES, DICTIONARY_LEN, FAMILY, MAX_CORRECTABLE,
    MIN_DISTANCE,
};

/// Unit-square position of the slot centre line (20 mm from the centre of a 50 mm tag).
const SLOT_T: f32 = UNIT_SLOT_T;
/// Positions across the slot's length (the slot spans 0.32..0.68).
const SLOT_POS: [f32; 5] = [0.38, 0.44, 0.5, 0.56, 0.62];
/// The same every 0.03 for a noisy frame, so that a thin slot is judged on the mean of
/// eleven samples.
const SLOT_POS_NOISY: [f32; 11] = [
    0.35, 0.38, 0.41, 0.44, 0.47, 0.5, 0.53, 0.56, 0.59, 0.62, 0.65,
];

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
    decide(&slot_scores(s))
}

/// [`find_slot`], and where it sees two candidates (on a small, foreshortened or blurred tag
/// a paper cell beside a thin border brightens the slot line of another side) the code
/// settles it: the best side must score at least [`BY_CODE_MIN`], read from it the cells
/// must be exactly a code with every cell at least [`BY_CODE_MARGIN`] from the midpoint, and
/// read from each other side they must be no code even with one bit corrected, or the same
/// code (codes 4, 7, 8, 10, 11 and 12 read alike turned) from a side that scores at least
/// [`SYMMETRIC_MARGIN`] less. Since a codeword and any turn of another differ in 3 bits, a
/// wrong side then needs three misread cells. The scores are sampled once for both.
pub fn find_slot_or_code(s: &TagSampler) -> Option<Slot> {
    let scores = slot_scores(s);
    decide(&scores).or_else(|| by_code(s, &scores.0))
}

/// What [`find_slot`] decides from the scores of [`slot_scores`].
fn decide((global, local, local_ok): &([f32; 4], [f32; 4], bool)) -> Option<Slot> {
    let by_planes = decide_slot(global);
    let by_neighbours = if *local_ok { decide_slot(local) } else { None };
    match (by_planes, by_neighbours) {
        (Some(a), Some(b)) if a.side != b.side => None,
        (Some(a), _) => Some(a),
        (None, b) => b,
    }
}

/// The code's part of [`find_slot_or_code`], on the sides' scores against the level planes.
fn by_code(s: &TagSampler, global: &[f32; 4]) -> Option<Slot> {
    let mut order = [0usize, 1, 2, 3];
    order.sort_unstable_by(|&a, &b| global[b].total_cmp(&global[a]));
    let (best, second) = (global[order[0]], global[order[1]]);
    if best < BY_CODE_MIN {
        return None;
    }
    let w = read_word(s, order[0]);
    if w.min_margin < BY_CODE_MARGIN {
        return None;
    }
    let id = lookup(w.bits, 0)?.id;
    for &k in &order[1..] {
        match lookup(read_word(s, k).bits, MAX_CORRECTABLE) {
            None => {}
            // A code that reads the same turned: only the slot tells the two sides apart.
            Some(m) if m.id == id && best - global[k] >= SYMMETRIC_MARGIN => {}
            Some(_) => return None,
        }
    }
    Some(Slot {
        side: order[0],
        score: best,
        runner_up: second,
    })
}

/// How far from the ink/paper midpoint every cell must read for [`find_slot_or_code`] to let
/// the code settle the slot. At 0.1 no tag of the tuning frames (288 a scenario) is read
/// rotated; 0.2 reads markedly fewer tags. Raise it if tags come out rotated.
pub const BY_CODE_MARGIN: f32 = 0.1;
/// Smallest slot score of the side that [`find_slot_or_code`] lets the code confirm: the slot
/// must still be seen, not only the code read. 0.3 reads only a couple more tags on the
/// tuning frames, with a slot barely seen.
pub const BY_CODE_MIN: f32 = 0.4;
/// How far the slot side's score must stand above a side from which the code reads the
/// same: the cells beside both slot lines are then alike, and so is the paper they spill
/// into them. 0.2 reads only one more tag on the tuning frames; lower lets a code that reads
/// the same turned settle a side whose slot hardly stands out.
pub const SYMMETRIC_MARGIN: f32 = 0.25;

/// The slot scores of the four sides, judged against the tag's level planes and against the
/// slot's neighbours, and whether the neighbours are clear enough to judge by
/// (what [`find_slot`] decides from).
pub fn slot_scores(s: &TagSampler) -> ([f32; 4], [f32; 4], bool) {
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
        let positions: &[f32] = if s.noisy { &SLOT_POS_NOISY } else { &SLOT_POS };
        for &u in positions {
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
        global[k] = sum / positions.len() as f32;
        local[k] = sum_local / positions.len() as f32;
    }
    (global, local, local_ok)
}

/// Whether the band's inner stripe (0.12-0.2 of the side in) reads ink beside every paper
/// cell of `code` read with the slot on quad side `slot_side`: the band runs whole round the
/// tag, the slot nearer its outer edge. A card or a finger laid along a side a few
/// millimetres deep leaves a quad narrower than the tag whose side is the cover's edge; that
/// quad's band then ends on the cells beside it (on the slot's side a paper cell there also
/// reads as the slot), and a paper cell reads in its stripe. At each paper cell beside a
/// side, the darker of two rows across the stripe (0.15 and 0.17 in), against the level
/// planes, must lie below [`BAND_STRIPE_MAX`]: one row alone, at 0.16, also refused two plain
/// tuning tags and 18 covered ones. (Beside an ink cell the stripe reads ink either way.)
pub fn band_is_whole(s: &TagSampler, code: u16, slot_side: usize) -> bool {
    for j in 0..4 {
        for u in [0.3f32, 0.5, 0.7] {
            // The stripe point and the cell beside it, in the slot's frame.
            let (a, b) = rot(j, u, 0.16);
            let cell = |v: f32| libm::roundf((v - 0.3) / 0.2).clamp(0.0, 2.0) as u16;
            if code >> (3 * cell(b) + cell(a)) & 1 == 1 {
                continue;
            }
            let mut darkest = f32::MAX;
            for t in [0.15f32, 0.17] {
                let (a, b) = rot(j, u, t);
                let (qa, qb) = rot(slot_side, a, b);
                darkest = darkest.min(s.normalise(qa, qb, s.raw(qa, qb)));
            }
            if darkest >= BAND_STRIPE_MAX {
                return false;
            }
        }
    }
    true
}

/// Largest level (0 ink, 1 paper) of the band's inner stripe beside a paper cell for
/// [`band_is_whole`]: a paper cell reads about 1 there, a finger or a shadow over the band
/// less.
pub const BAND_STRIPE_MAX: f32 = 0.85;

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
            let (cs, ct) = (
                UNIT_FIRST_CELL + UNIT_CELL * c as f32,
                UNIT_FIRST_CELL + UNIT_CELL * r as f32,
            );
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
    fn old_paths_still_name_the_model_dictionary() {
        assert_eq!(CODES.len(), DICTIONARY_LEN);
        assert_eq!(DICTIONARY_LEN, 13);
        assert_eq!(FAMILY, "trax9");
        assert_eq!(lookup(CODES[7] ^ 1, 1).map(|m| m.id), Some(7));
    }

    #[test]
    fn the_codes_that_read_alike_turned_are_the_ones_the_slot_rule_names() {
        // `find_slot_or_code` lets only the slot tell the sides of these apart.
        let alike: std::vec::Vec<usize> = (0..DICTIONARY_LEN)
            .filter(|&id| {
                let c = CODES[id];
                [rot90(c), rot90(rot90(c)), rot90(rot90(rot90(c)))]
                    .iter()
                    .any(|t| lookup(*t, MAX_CORRECTABLE).is_some_and(|m| m.id as usize == id))
            })
            .collect();
        assert_eq!(alike, [4, 7, 8, 10, 11, 12]);
    }
}
