//! The tracker, the wire's Config and a profile accept and refuse the same values at both
//! edges of every range they share (the ranges are defined once, in trax_model::params).

use board_config::Profile;
use std::fmt::Debug;
use std::ops::RangeInclusive;
use trax_tracker::params::Params;
use trax_wire::config::{self, Config};

/// Whether the tracker, a wire `Config` and a profile accept a value (`None`: that side does
/// not carry the field).
type Sides = [Option<bool>; 3];

const SIDES: [&str; 3] = ["the tracker's Params", "the wire's Config", "a profile"];

fn tracker(f: impl FnOnce(&mut Params)) -> Option<bool> {
    let mut p = Params::default();
    f(&mut p);
    Some(p.validate().is_ok())
}

fn wire(f: impl FnOnce(&mut Config)) -> Option<bool> {
    let mut c = Config::default();
    f(&mut c);
    Some(c.validate().is_ok())
}

fn profile(f: impl FnOnce(&mut board_config::Tracker)) -> Option<bool> {
    let mut p = Profile::default();
    f(&mut p.tracker);
    Some(p.problems("p.toml").is_empty())
}

/// The range's ends and, where the type has them, the values just outside.
fn edges<T: Copy + TryFrom<i64> + Into<i64>>(r: &RangeInclusive<T>) -> Vec<T> {
    let (lo, hi): (i64, i64) = ((*r.start()).into(), (*r.end()).into());
    [lo - 1, lo, hi, hi + 1]
        .into_iter()
        .filter_map(|v| T::try_from(v).ok())
        .collect()
}

/// Asserts that every side that carries `field` accepts exactly the values in `range`.
fn agree<T: Copy + PartialOrd + Debug>(
    field: &str,
    range: &RangeInclusive<T>,
    values: &[T],
    sides: impl Fn(T) -> Sides,
) {
    let mut refused = 0;
    for &v in values {
        let want = range.contains(&v);
        refused += usize::from(!want);
        for (side, got) in SIDES.iter().zip(sides(v)) {
            if let Some(got) = got {
                assert_eq!(
                    got, want,
                    "{field} = {v:?}: {side} disagrees with {range:?}"
                );
            }
        }
    }
    assert!(refused > 0, "{field}: no value outside {range:?} was tried");
}

#[test]
fn tracker_wire_and_profile_agree_on_every_shared_range() {
    let r = config::WELLNER_WINDOW;
    agree("wellner_window", &r, &edges(&r), |v| {
        [
            tracker(|p| p.wellner_window = v),
            wire(|c| c.wellner_window = v),
            profile(|t| t.wellner_window = Some(v)),
        ]
    });
    let r = config::WELLNER_PERCENT;
    agree("wellner_percent", &r, &edges(&r), |v| {
        [
            tracker(|p| p.wellner_percent = v),
            wire(|c| c.wellner_percent = v),
            profile(|t| t.wellner_percent = Some(v)),
        ]
    });
    let r = config::TILE_SIZE;
    agree("tile_size", &r, &edges(&r), |v| {
        [
            tracker(|p| p.tile_size = v),
            wire(|c| c.tile_size = v),
            profile(|t| t.tile_size = Some(v)),
        ]
    });
    let r = config::MIN_CONTRAST;
    agree("min_contrast", &r, &edges(&r), |v| {
        [
            tracker(|p| p.min_contrast = v),
            wire(|c| c.min_contrast = v),
            profile(|t| t.min_contrast = Some(v)),
        ]
    });
    let r = config::MIN_CONTRAST_PERCENT;
    agree("min_contrast_percent", &r, &edges(&r), |v| {
        [
            tracker(|p| p.min_contrast_percent = v),
            None,
            profile(|t| t.min_contrast_percent = Some(v)),
        ]
    });
    let r = config::MIN_AREA_PX;
    agree("min_area_px", &r, &edges(&r), |v| {
        [
            tracker(|p| p.min_area_px = v),
            wire(|c| c.min_area_px = v),
            profile(|t| t.min_area_px = Some(v)),
        ]
    });
    let r = config::MAX_BIT_ERRORS;
    agree("max_bit_errors", &r, &edges(&r), |v| {
        [
            tracker(|p| p.max_bit_errors = v),
            wire(|c| c.max_bit_errors = v),
            profile(|t| t.max_bit_errors = Some(v)),
        ]
    });
    let r = config::MIN_TAG_CONTRAST;
    agree("min_tag_contrast", &r, &edges(&r), |v| {
        [
            tracker(|p| p.min_tag_contrast = v),
            wire(|c| c.min_tag_contrast = v),
            profile(|t| t.min_tag_contrast = Some(v)),
        ]
    });
}

#[test]
fn max_area_agrees_in_thousandths_and_as_a_fraction() {
    // The wire carries thousandths, the tracker and a profile the fraction: p / 1000 must be
    // accepted exactly where p is.
    let r = config::MAX_AREA_PERMILLE;
    assert_eq!((*r.start(), *r.end()), (1, 1000));
    agree("max_area_permille", &r, &edges(&r), |v| {
        let frac = v as f32 / 1000.0;
        [
            tracker(|p| p.max_area_frac = frac),
            wire(|c| c.max_area_permille = v),
            profile(|t| t.max_area_frac = Some(frac)),
        ]
    });
    let r = config::MAX_AREA_FRAC;
    agree("max_area_frac", &r, &[0.0, 0.0009, 1.0001, f32::NAN], |v| {
        [
            tracker(|p| p.max_area_frac = v),
            None,
            profile(|t| t.max_area_frac = Some(v)),
        ]
    });
}

#[test]
fn a_profile_cannot_ask_for_more_tags_than_a_frame_holds() {
    let r = board_config::TAGS_PER_FRAME;
    assert_eq!((*r.start(), *r.end() as usize), (1, trax_wire::MAX_TAGS));
    agree("max_tags", &r, &edges(&r), |v| {
        [None, None, profile(|t| t.max_tags = Some(v))]
    });
    let e = Profile::from_toml("[tracker]\nmax_tags = 64\n", "p.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.toml: tracker.max_tags = 64: expected 1..=32 tags per frame (a Frame holds at most that many)"
    );
}

/// The frame budget's keys: a share the tracker cannot give is refused by name, with its
/// range; the daemon maps the rest onto the tracker's `Budget`.
#[test]
fn a_profile_budget_out_of_range_is_refused_by_name() {
    let e = Profile::from_toml("[tracker]\nbudget_known_searches = 17\n", "p.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.toml: tracker.budget_known_searches = 17: expected 0..=16 tracks a frame"
    );
    let e = Profile::from_toml("[tracker]\nbudget_decodes = 0\n", "p.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.toml: tracker.budget_decodes = 0: expected 1..=1024 quads a frame"
    );
    let p = Profile::from_toml(
        "[tracker]\nbudget_windows = 0\nbudget_window_border_pixels = 5000\n",
        "p.toml",
    )
    .expect("in range");
    assert_eq!(p.tracker.budget_windows, Some(0));
    assert_eq!(p.tracker.budget_window_border_pixels, Some(5000));
}

#[test]
fn profile_messages_state_the_shared_range() {
    let e = Profile::from_toml("[tracker]\nwellner_percent = 51\n", "p.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.toml: tracker.wellner_percent = 51: expected 0..=50 percent"
    );
    let e = Profile::from_toml("[tracker]\nmax_area_frac = 0.0\n", "p.toml").unwrap_err();
    assert_eq!(
        e.to_string(),
        "p.toml: tracker.max_area_frac = 0: expected a fraction of the frame: 0.001..=1"
    );
}
