//! The dictionary's rules, shared by `build.rs` (which searches for the codes) and
//! [`crate::dictionary`] (which serves them), so that both apply the very same definitions.

/// Guaranteed Hamming distance between codes and rotations of other codes.
pub const MIN_DISTANCE: u32 = 3;

/// Fewest and most set cells a code may have: an all-paper or all-ink window reads as no tag.
pub const SET_CELLS: core::ops::RangeInclusive<u32> = 2..=7;

/// Rotates a 3x3 word by 90 degrees clockwise (as seen on the printed face; bit b = 3r + c).
pub const fn rot90(code: u16) -> u16 {
    let mut out = 0u16;
    let mut r = 0;
    while r < 3 {
        let mut c = 0;
        while c < 3 {
            // The cell that lands at (r, c) after a clockwise turn came from (2 - c, r).
            if (code >> (3 * (2 - c) + r)) & 1 == 1 {
                out |= 1 << (3 * r + c);
            }
            c += 1;
        }
        r += 1;
    }
    out
}

/// True when `a` is at least [`MIN_DISTANCE`] bits from `b` and from each rotation of `b`.
pub const fn compatible(a: u16, b: u16) -> bool {
    let mut r = b;
    let mut turn = 0;
    while turn < 4 {
        if (a ^ r).count_ones() < MIN_DISTANCE {
            return false;
        }
        r = rot90(r);
        turn += 1;
    }
    true
}
