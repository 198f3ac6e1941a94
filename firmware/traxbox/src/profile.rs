//! Profile to tracker and wire: board-config's plain values mapped onto the tracker's and the
//! protocol's types (board-config depends on neither, so the mapping lives here).

use board_config::{Profile, Tracker};
use trax_tracker::params::{Budget, Limits, Params, ThresholdMethod};

/// The tracker parameters a profile's `[tracker]` section asks for; keys it leaves out keep
/// the tracker's defaults.
pub fn params(t: &Tracker) -> Params {
    let d = Params::default();
    Params {
        threshold: t.threshold.unwrap_or(d.threshold),
        wellner_window: t.wellner_window.unwrap_or(d.wellner_window),
        wellner_percent: t.wellner_percent.unwrap_or(d.wellner_percent),
        tile_size: t.tile_size.unwrap_or(d.tile_size),
        min_contrast: t.min_contrast.unwrap_or(d.min_contrast),
        min_contrast_percent: t.min_contrast_percent.unwrap_or(d.min_contrast_percent),
        min_area_px: t.min_area_px.unwrap_or(d.min_area_px),
        max_area_frac: t.max_area_frac.unwrap_or(d.max_area_frac),
        max_bit_errors: t.max_bit_errors.unwrap_or(d.max_bit_errors),
        min_tag_contrast: t.min_tag_contrast.unwrap_or(d.min_tag_contrast),
        refine_edges: t.refine_edges.unwrap_or(d.refine_edges),
        ..d
    }
}

/// The start-up limits a profile asks for (tags per frame and the frame budget; the rest at
/// their defaults).
pub fn limits(t: &Tracker) -> Limits {
    let d = Limits::default();
    let b = d.budget;
    Limits {
        max_tags: t
            .max_tags
            .map_or(d.max_tags, usize::from)
            .min(trax_wire::MAX_TAGS),
        budget: Budget {
            decodes: t.budget_decodes.unwrap_or(b.decodes),
            windows: t.budget_windows.unwrap_or(b.windows),
            window_pixels: t.budget_window_pixels.unwrap_or(b.window_pixels),
            window_border_pixels: t
                .budget_window_border_pixels
                .unwrap_or(b.window_border_pixels),
            border_pixels: t.budget_border_pixels.unwrap_or(b.border_pixels),
            bitten_borders: t.budget_bitten_borders.unwrap_or(b.bitten_borders),
            partial_reads: t.budget_partial_reads.unwrap_or(b.partial_reads),
            interiors: t.budget_interiors.unwrap_or(b.interiors),
            known_searches: t.budget_known_searches.unwrap_or(b.known_searches),
        },
        ..d
    }
}

/// Tracker parameters as a `Config` message carries them.
pub fn to_wire(p: &Params) -> trax_wire::Config {
    trax_wire::Config {
        threshold: p.threshold.wire_code(),
        wellner_window: p.wellner_window,
        wellner_percent: p.wellner_percent,
        tile_size: p.tile_size,
        min_contrast: p.min_contrast,
        min_area_px: p.min_area_px,
        max_area_permille: (p.max_area_frac * 1000.0).round().clamp(1.0, 1000.0) as u16,
        max_bit_errors: p.max_bit_errors,
        min_tag_contrast: p.min_tag_contrast,
        refine_edges: p.refine_edges,
    }
}

/// A `SetConfig` from the host applied over `current` (fields the message lacks are kept);
/// out-of-range values are an error.
pub fn from_wire(
    c: &trax_wire::Config,
    current: &Params,
) -> Result<Params, trax_wire::ConfigError> {
    c.validate()?;
    Ok(Params {
        // `validate` refused any code that names no method.
        threshold: ThresholdMethod::from_wire_code(c.threshold).unwrap_or(current.threshold),
        wellner_window: c.wellner_window,
        wellner_percent: c.wellner_percent,
        tile_size: c.tile_size,
        min_contrast: c.min_contrast,
        min_area_px: c.min_area_px,
        max_area_frac: c.max_area_permille as f32 / 1000.0,
        max_bit_errors: c.max_bit_errors,
        min_tag_contrast: c.min_tag_contrast,
        refine_edges: c.refine_edges,
        ..*current
    })
}

/// The Hello a board with this profile sends at start: optics, tag size and dictionary.
pub fn hello(p: &Profile, width: usize, height: usize) -> trax_wire::Hello {
    let i = p.camera.effective_intrinsics();
    let mut firmware = heapless::String::new();
    let _ = firmware.push_str(env!("CARGO_PKG_VERSION"));
    let mut family = heapless::String::new();
    let _ = family.push_str(trax_tracker::FAMILY);
    let mut codes = heapless::Vec::new();
    for &c in trax_tracker::code::CODES.iter().take(trax_wire::MAX_CODES) {
        let _ = codes.push(c);
    }
    trax_wire::Hello {
        protocol: trax_wire::PROTOCOL_VERSION,
        firmware,
        width: width as u16,
        height: height as u16,
        fx: i.fx as f32,
        fy: i.fy as f32,
        cx: i.cx as f32,
        cy: i.cy as f32,
        dist: p.camera.distortion.map(|d| d as f32),
        tag_size_mm: p.tags.tag_mm as f32,
        family,
        codes,
    }
}

/// A profile key that names a tag ID the tracker's dictionary does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {key} names tag {id}: expected an ID of the {} dictionary, 0..={}; pick one from `traxbox tags list`", trax_tracker::FAMILY, trax_tracker::DICTIONARY_LEN - 1)]
pub struct TagIdError {
    /// The profile's name as given to [`check_tag_ids`].
    pub file: String,
    /// The key, e.g. `tags.track`.
    pub key: &'static str,
    /// The ID it names.
    pub id: u16,
}

/// Checks the profile's tag roles against the tracker's dictionary.
pub fn check_tag_ids(p: &Profile, file: &str) -> Result<(), TagIdError> {
    let n = trax_tracker::DICTIONARY_LEN as u16;
    let t = &p.tags;
    let roles = [
        ("tags.board_ul", t.board_ul),
        ("tags.board_ur", t.board_ur),
        ("tags.board_lr", t.board_lr),
        ("tags.start", t.start),
    ];
    for (key, id) in roles
        .into_iter()
        .chain(t.track.iter().map(|&i| ("tags.track", i)))
    {
        if id >= n {
            return Err(TagIdError {
                file: file.to_string(),
                key,
                id,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_defaults_are_the_tracker_defaults() {
        assert_eq!(params(&Tracker::default()), Params::default());
        assert_eq!(limits(&Tracker::default()), Limits::default());
        let t = Tracker {
            tile_size: Some(16),
            threshold: Some(ThresholdMethod::Wellner),
            max_tags: Some(20),
            ..Tracker::default()
        };
        let p = params(&t);
        assert_eq!((p.tile_size, p.threshold), (16, ThresholdMethod::Wellner));
        assert_eq!(p.min_area_px, Params::default().min_area_px);
        assert_eq!(limits(&t).max_tags, 20);
        assert_eq!(limits(&t).budget, Budget::DEFAULT);
        let t = Tracker {
            budget_windows: Some(0),
            budget_decodes: Some(40),
            budget_known_searches: Some(16),
            ..Tracker::default()
        };
        let b = limits(&t).budget;
        assert_eq!((b.windows, b.decodes, b.known_searches), (0, 40, 16));
        assert_eq!(b.window_pixels, Budget::DEFAULT.window_pixels);
        let d = Params::default();
        assert_eq!(from_wire(&to_wire(&d), &d), Ok(d));
    }

    #[test]
    fn wire_config_round_trips_and_rejects_out_of_range() {
        let p = Params {
            tile_size: 16,
            max_area_frac: 0.25,
            threshold: ThresholdMethod::Wellner,
            ..Params::default()
        };
        assert_eq!(from_wire(&to_wire(&p), &p), Ok(p));
        let mut c = to_wire(&p);
        c.tile_size = 2;
        assert!(from_wire(&c, &p).is_err());
    }

    #[test]
    fn hello_carries_optics_and_dictionary() {
        let h = hello(&Profile::default(), 640, 480);
        assert_eq!((h.width, h.height), (640, 480));
        assert!((h.fx - 502.3).abs() < 0.1);
        assert_eq!(h.codes.len(), trax_tracker::DICTIONARY_LEN);
        assert_eq!(h.family.as_str(), "trax9");
    }

    #[test]
    fn default_roles_fit_the_dictionary_and_big_ids_do_not() {
        let mut p = Profile::default();
        assert_eq!(check_tag_ids(&p, "p.toml"), Ok(()));
        p.tags.track.push(40);
        let e = check_tag_ids(&p, "p.toml").unwrap_err();
        assert_eq!((e.key, e.id), ("tags.track", 40));
        assert_eq!(
            e.to_string(),
            "p.toml: tags.track names tag 40: expected an ID of the trax9 dictionary, 0..=12; pick one from `traxbox tags list`"
        );
    }
}
