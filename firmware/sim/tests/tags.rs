//! The printed tag: docs/tag-spec.md geometry, rasterised tags and sheets.

use trax_model::dictionary::{cell_is_ink, DICTIONARY_LEN};
use trax_sim::sheet::{sheet_pages, SheetTag};
use trax_sim::tag::{is_ink, material, rasterize, Material};
use trax_sim::Ink;

#[test]
fn geometry_matches_tag_spec_for_every_code() {
    for id in 0..DICTIONARY_LEN as u16 {
        for r in 0..3 {
            for c in 0..3 {
                let u = -10.0 + 10.0 * c as f64;
                let v = 10.0 - 10.0 * r as f64;
                assert_eq!(
                    is_ink(id, 50.0, u, v),
                    cell_is_ink(id, r, c),
                    "id {id} cell {r},{c}"
                );
                // Scaled tags scale every length.
                assert_eq!(is_ink(id, 100.0, 2.0 * u, 2.0 * v), cell_is_ink(id, r, c));
            }
        }
        // Border, slot, quiet zone, outside.
        assert!(is_ink(id, 50.0, -20.0, 0.0) && is_ink(id, 50.0, 0.0, -20.0));
        assert!(is_ink(id, 50.0, 0.0, 22.5) && is_ink(id, 50.0, 0.0, 17.0));
        assert_eq!(material(id, 50.0, 0.0, 20.0), Material::Paper, "slot");
        assert_eq!(material(id, 50.0, 8.5, 20.0), Material::Paper, "slot end");
        assert!(is_ink(id, 50.0, 10.0, 20.0), "beyond the slot");
        assert_eq!(material(id, 50.0, 27.0, 0.0), Material::Paper, "quiet zone");
        assert_eq!(material(id, 50.0, 31.0, 0.0), Material::Outside);
    }
}

#[test]
fn rasterised_tag_has_quiet_zone_slot_and_cells() {
    let (side, px) = rasterize(9, 100).unwrap();
    assert_eq!(side, 120);
    let at = |x: usize, y: usize| px[y * side + x];
    assert_eq!(at(5, 60), 255, "quiet zone");
    assert_eq!(at(15, 60), 0, "left border");
    assert_eq!(
        at(60, 20),
        255,
        "slot centre (y = 20 mm is 10 px below the top edge + quiet)"
    );
    assert_eq!(at(60, 14), 0, "border above the slot");
    for r in 0..3 {
        for c in 0..3 {
            let (x, y) = (10 + 30 + 20 * c, 10 + 30 + 20 * r);
            assert_eq!(at(x, y) == 0, cell_is_ink(9, r, c), "cell {r},{c}");
        }
    }
    // Anti-aliased: an edge between pixels gives a mid grey at 50.5 px... here edges fall on
    // pixel boundaries, so every pixel is pure; an odd size splits one.
    let (side, px) = rasterize(9, 105).unwrap();
    assert!(px.iter().any(|&p| p > 0 && p < 255) && side == 105 + 22);
}

#[test]
fn sheet_is_a4_at_true_scale_with_every_label() {
    let tags: Vec<SheetTag> = (0..13u16)
        .map(|id| SheetTag {
            id,
            role: format!("role<{id}>"),
            ink: if id < 4 { Ink::Black } else { Ink::DarkBlue },
        })
        .collect();
    let pages = sheet_pages(&tags).unwrap();
    assert_eq!(pages.len(), 2);
    let all = pages.concat();
    for p in &pages {
        assert!(p.contains(r#"width="210mm" height="297mm" viewBox="0 0 210 297""#));
    }
    for id in 0..13 {
        assert!(
            all.contains(&format!("ID {id} · role&lt;{id}&gt;")),
            "label of {id}"
        );
    }
    assert_eq!(all.matches(Ink::DarkBlue.svg_color()).count(), 9);
    // Outer square of the first tag: 50 mm wide in page units.
    let first = pages[0].split("<path d=\"M").nth(1).unwrap();
    let nums: Vec<f64> = first
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .filter_map(|s| s.parse().ok())
        .take(3)
        .collect();
    assert!(
        (nums[2] - nums[0] - 50.0).abs() < 1e-9,
        "first ink row spans {nums:?}"
    );
    assert!(sheet_pages(&[]).is_err());
    assert!(sheet_pages(&[SheetTag {
        id: 20,
        role: "x".into(),
        ink: Ink::Black
    }])
    .is_err());
}
