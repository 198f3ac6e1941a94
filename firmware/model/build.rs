//! Generates the trax9 dictionary (see docs/tag-spec.md, "Identity") by an exhaustive,
//! deterministic clique search, so the code list is derived, not typed in.
//!
//! The rules (rotation, minimum distance, set cells) are `src/rules.rs`, the same file the
//! crate serves them from; `src/dictionary.rs` checks the result against them in its tests.

use std::{env, fs, path::PathBuf};

#[path = "src/rules.rs"]
mod rules;

use rules::{compatible, SET_CELLS};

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
    println!("cargo:rerun-if-changed=src/rules.rs");
    let cands: Vec<u16> = (0u16..512)
        .filter(|c| SET_CELLS.contains(&c.count_ones()))
        .collect();
    let mut dict = Vec::new();
    assert!(search(&mut dict, &cands, 13), "no 13-code trax9 dictionary");
    let out = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR for build scripts"))
        .join("dictionary.rs");
    let list: Vec<String> = dict.iter().map(|c| format!("0b{c:09b}")).collect();
    fs::write(
        out,
        format!(
            "/// The trax9 codes, indexed by tag ID (bit b = 3r + c, set = ink).\npub const CODES: [u16; {}] = [{}];\n",
            dict.len(),
            list.join(", ")
        ),
    )
    .expect("the build's OUT_DIR is writable");
}
