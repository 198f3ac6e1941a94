//! Generates the trax9 dictionary (see docs/tag-spec.md, "Identity") by an exhaustive,
//! deterministic clique search, so the code list is derived, not typed in.
//!
//! The search is the only place the dictionary's rules are applied; `src/dictionary.rs`
//! checks the result against them again in its tests.

use std::{env, fs, path::PathBuf};

/// Rotates a 3x3 code by 90 degrees clockwise (bit b = 3r + c).
fn rot90(code: u16) -> u16 {
    let mut out = 0;
    for r in 0..3 {
        for c in 0..3 {
            // The cell that lands at (r, c) after a clockwise turn came from (2 - c, r).
            if code >> (3 * (2 - c) + r) & 1 == 1 {
                out |= 1 << (3 * r + c);
            }
        }
    }
    out
}

/// True when `a` is at least 3 bits from `b` and from each rotation of `b`.
fn compatible(a: u16, b: u16) -> bool {
    let mut r = b;
    for _ in 0..4 {
        if (a ^ r).count_ones() < 3 {
            return false;
        }
        r = rot90(r);
    }
    true
}

fn search(cur: &mut Vec<u16>, cand: &[u16], target: usize) -> bool {
    if cur.len() >= target {
        return true;
    }
    for (i, &c) in cand.iter().enumerate() {
        if cur.len() + cand.len() - i < target {
            return false;
        }
        let rest: Vec<u16> = cand[i + 1..]
            .iter()
            .copied()
            .filter(|&x| compatible(c, x) && compatible(x, c))
            .collect();
        cur.push(c);
        if search(cur, &rest, target) {
            return true;
        }
        cur.pop();
    }
    false
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    // Codes with 2..=7 set cells only: an all-paper or all-ink window reads as no tag.
    let cands: Vec<u16> = (0u16..512)
        .filter(|c| (2..=7).contains(&c.count_ones()))
        .collect();
    let mut dict = Vec::new();
    assert!(search(&mut dict, &cands, 13), "no 13-code trax9 dictionary");
    let out = PathBuf::from(env::var("OUT_DIR").unwrap()).join("dictionary.rs");
    let list: Vec<String> = dict.iter().map(|c| format!("0b{c:09b}")).collect();
    fs::write(
        out,
        format!(
            "/// The trax9 codes, indexed by tag ID (bit b = 3r + c, set = ink).\npub const CODES: [u16; {}] = [{}];\n",
            dict.len(),
            list.join(", ")
        ),
    )
    .unwrap();
}
