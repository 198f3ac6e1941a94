//! Detection scoring against the simulator's ground truth, shared by the detection tests and
//! the tuning example (`examples/eval.rs`).
//!
//! Seeds come in three sets: [`TUNE`] frames are the ones parameters were tuned on (the
//! example prints their failures); [`HELD_OUT`] frames were never looked at while tuning,
//! and the test and the README report them; [`VERDICT`] frames, a third held-out set, were
//! fixed with their number (288 a scenario) before they were first run, for issue 12's
//! verdict. The textured frames ([`evaluate_textured`]) have seed sets of their own
//! ([`trax_sim::textured::TexturedSet`]).
#![allow(dead_code)]

use trax_model::tag::centre as quad_centre;
use trax_sim::{Domain, Renderer, Scenario, Scene};
use trax_testkit::num::dist;
use trax_tracker::{CameraModel, Detector, GrayView, Limits, Params};

/// Which seeds a run draws its scenes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedSet {
    /// Seeds the parameters were tuned on.
    Tune,
    /// Seeds kept out of tuning.
    HeldOut,
    /// A third set, kept out of tuning and out of every earlier measurement.
    Verdict,
}

/// Tuning seeds.
pub const TUNE: SeedSet = SeedSet::Tune;
/// Held-out seeds.
pub const HELD_OUT: SeedSet = SeedSet::HeldOut;
/// Verdict seeds (held out, 288 frames a scenario: run on 91548a9 and again on 99b8186,
/// never tuned on).
pub const VERDICT: SeedSet = SeedSet::Verdict;

/// The seed of frame `k` of `scenario` in `set`.
pub fn seed(set: SeedSet, scenario: Scenario, k: u64) -> u64 {
    match set {
        SeedSet::Tune => 1000 + k * 7919 + scenario as u64 * 104729,
        // A first held-out set (9_000_017 + k * 15_485_863 + scenario * 2_750_159) was run
        // in aggregate during development; this one was first run for the final figures.
        SeedSet::HeldOut => 71_000_003 + k * 19_999_999 + scenario as u64 * 3_333_331,
        // Fixed after the held-out set's 32 and 288 frames a scenario disagreed about the
        // targets (0.973 and 0.982 overall); never run before that.
        SeedSet::Verdict => 523_000_009 + k * 27_644_437 + scenario as u64 * 5_555_567,
    }
}

/// Results of one evaluation run.
#[derive(Debug, Default, Clone)]
pub struct Score {
    /// Tags in the scenes, in view or not.
    pub rendered: usize,
    /// Tags fully visible and not washed out (paper and ink at least 10 levels apart).
    pub eligible: usize,
    /// Eligible tags found with the right ID.
    pub found: usize,
    /// Detections on a true tag with another ID.
    pub wrong_id: usize,
    /// Detections with the right ID but corners in another order (read rotated or mirrored).
    pub rotated: usize,
    /// Detections on no true tag.
    pub false_pos: usize,
    /// Sum of squared corner errors, px^2.
    pub sq_err: f64,
    /// Corners in `sq_err`.
    pub corners: usize,
    /// Eligible tags under 60 px a side, and those of them read rotated.
    pub small: usize,
    /// Small tags read rotated.
    pub small_rotated: usize,
    /// Found tags whose contrast the detector measured under its limit (`min_tag_contrast`).
    pub faint: usize,
    /// (seed, true ID, side px, contrast) of eligible tags that were missed.
    pub misses: Vec<(u64, u16, f64, f64)>,
    /// (side px, RMS corner error px) of every found tag.
    pub errors: Vec<(f64, f64)>,
    /// Mean outward corner error (px, along the centre-to-corner direction) of every found tag.
    pub outward: Vec<f64>,
    /// The contrast the detector measured on every found tag (grey levels).
    pub contrasts: Vec<f32>,
}

impl Score {
    /// Found / eligible.
    pub fn rate(&self) -> f64 {
        self.found as f64 / self.eligible.max(1) as f64
    }
    /// RMS corner error, px.
    pub fn rmse(&self) -> f64 {
        (self.sq_err / self.corners.max(1) as f64).sqrt()
    }
    /// Adds another run's counts.
    pub fn add(&mut self, o: &Score) {
        self.rendered += o.rendered;
        self.eligible += o.eligible;
        self.found += o.found;
        self.wrong_id += o.wrong_id;
        self.rotated += o.rotated;
        self.false_pos += o.false_pos;
        self.sq_err += o.sq_err;
        self.corners += o.corners;
        self.small += o.small;
        self.small_rotated += o.small_rotated;
        self.faint += o.faint;
        self.misses.extend_from_slice(&o.misses);
        self.errors.extend_from_slice(&o.errors);
        self.outward.extend_from_slice(&o.outward);
        self.contrasts.extend_from_slice(&o.contrasts);
    }
    /// One table row.
    pub fn row(&self, name: &str) -> String {
        format!(
            "{:<16} found {:>4}/{:<4} ({:.3})  wrong id {}  rotated {}  false pos {}  corner rmse {:.3} px  faint {}",
            name,
            self.found,
            self.eligible,
            self.rate(),
            self.wrong_id,
            self.rotated,
            self.false_pos,
            self.rmse(),
            self.faint
        )
    }
}

/// How scenes are drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Scenes {
    /// The reference simulator ([`Scene::random`]): 2.2 gamma, the default lens.
    Reference,
    /// Domain-randomised ([`Domain::scene`]); the detector gets the nominal lens.
    Randomised,
    /// Randomised, with dim rooms darker than the domain's: lit paper at grey 18-30.
    DarkRoom,
}

/// The scene of frame `seed`.
pub fn scene(kind: Scenes, scenario: Scenario, seed: u64) -> (Scene, trax_sim::Camera) {
    let (w, h) = (640, 480);
    match kind {
        Scenes::Reference => {
            let s = Scene::random(seed, scenario, 16, w, h).expect("scene");
            let c = s.camera;
            (s, c)
        }
        Scenes::Randomised | Scenes::DarkRoom => {
            let mut d = Domain::default();
            if kind == Scenes::DarkRoom {
                d.dim_paper = [18.0, 30.0];
            }
            // Switches for finding what costs accuracy (the tuning example sets them).
            if std::env::var("DOM_NOJPEG").is_ok() {
                d.jpeg_chance = 0.0;
            }
            if std::env::var("DOM_FOCUS").is_ok() {
                d.defocus_px = [0.4, 0.4];
            }
            if std::env::var("DOM_NOK1").is_ok() {
                d.k1 = [0.0, 0.0];
            }
            if std::env::var("DOM_K1").is_ok() {
                d.k1 = [-0.3, -0.3];
            }
            if let Some(lo) = std::env::var("DOM_DIM_PAPER")
                .ok()
                .and_then(|v| v.parse::<f64>().ok())
            {
                // Dim scenes darker than the domain's: lit paper from `lo` to `lo` + 12.
                d.dim_paper = [lo, lo + 12.0];
            }
            if std::env::var("DOM_NOGLOSS").is_ok() {
                d.gloss_chance = 0.0;
            }
            let mut s = d.scene(seed, scenario, 16, w, h).expect("scene");
            if std::env::var("DOM_TONE22").is_ok() {
                s.response.tone = trax_sim::ToneCurve::Gamma(2.2);
                s.response.black_level = 0.0;
            }
            if std::env::var("DOM_NONOISE").is_ok() {
                s.noise = false;
            }
            let c = d.nominal_camera(&s, seed);
            (s, c)
        }
    }
}

/// The tracker's model of a simulator camera.
pub fn model(c: &trax_sim::Camera) -> CameraModel {
    c.model()
}

/// Scores `frames` frames of `scenario` from `set`.
/// With `lens`, the detector is given the nominal lens (as the pipeline does).
pub fn evaluate(
    kind: Scenes,
    scenario: Scenario,
    set: SeedSet,
    frames: u64,
    params: Params,
    lens: bool,
) -> Score {
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let mut det = Detector::boxed(w, h, params, Limits::default()).expect("tracker storage");
    let mut score = Score::default();
    for k in 0..frames {
        let seed = seed(set, scenario, k);
        let (scene, nominal) = scene(kind, scenario, seed);
        det.set_lens(lens.then(|| model(&nominal)));
        let truth = renderer.render(&scene, seed).expect("render");
        let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
        det.detect(&view).expect("detect");
        if std::env::var("NOISE").is_ok() {
            let st = det.stats();
            eprintln!(
                "seed {seed} noise {} edge {} smoothed {} tags {} windows {} rescued {} decodes {} window_px {} window_border_px {}",
                st.noise, st.edge_range, st.smoothed, st.tags, st.spent.windows, st.rescued, st.spent.decodes, st.spent.window_pixels, st.spent.window_border_pixels
            );
        }
        let found = det.detect(&view).expect("detect");
        let eligible: Vec<bool> = truth
            .tags
            .iter()
            .map(|t| t.visible >= 0.999 && t.contrast >= 10.0)
            .collect();
        score_frame(seed, &truth, found, &eligible, params, &mut score);
    }
    score
}

/// Scores `frames` textured frames ([`trax_sim::textured`]: busy tables, hands) of
/// `scenario` from `set`, the detector given each frame's nominal lens. A tag counts as
/// visible when it is wholly in view (`visible` >= 0.999), not washed out (contrast >= 10)
/// and its cover truth ([`trax_sim::cover_truth`]) hides no corner, no stretch of its outline,
/// no cell, no slot and nothing of its outer square; a detection on a partly hidden tag is
/// neither found nor missed, but a wrong ID there is still a wrong ID.
pub fn evaluate_textured(
    scenario: Scenario,
    set: trax_sim::textured::TexturedSet,
    frames: u64,
    params: Params,
) -> Score {
    use trax_sim::textured;
    let (w, h) = (textured::WIDTH, textured::HEIGHT);
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let mut det = Detector::boxed(w, h, params, Limits::default()).expect("tracker storage");
    let mut score = Score::default();
    for k in 0..frames {
        let seed = textured::seed(set, scenario, k);
        let (scene, nominal) = textured::scene(scenario, seed).expect("textured scene");
        det.set_lens(Some(model(&nominal)));
        let truth = renderer.render(&scene, seed).expect("render");
        let covers = trax_sim::cover_truth(&scene);
        let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
        let found = det.detect(&view).expect("detect").to_vec();
        if std::env::var("NOISE").is_ok() {
            let st = det.stats();
            eprintln!(
                "seed {seed} tags {} windows {} rescued {} window_px {} window_border_px {} partial_reads {} interiors {} partial {} stopped {:?} contours {} quads {} limits {:?}",
                st.tags, st.spent.windows, st.rescued, st.spent.window_pixels, st.spent.window_border_pixels, st.spent.partial_reads, st.spent.interiors, st.partial, st.spent.stopped, st.contours, st.quads, st.limits
            );
        }
        let eligible: Vec<bool> = truth
            .tags
            .iter()
            .zip(&covers)
            .map(|(t, c)| {
                t.visible >= 0.999
                    && t.contrast >= 10.0
                    && c.corners == 0
                    && c.border == 0.0
                    && !c.code_hidden()
                    && c.outer == 0.0
            })
            .collect();
        score_frame(seed, &truth, &found, &eligible, params, &mut score);
    }
    score
}

/// The true tag whose centre is nearest detection `d`'s centre, among those wholly in
/// front of the camera: its index and that distance (px); `None` when there is none.
pub fn nearest_true_tag(
    truth: &trax_sim::FrameTruth,
    d: &trax_tracker::Detection,
) -> Option<(usize, f64)> {
    let dc = quad_centre(&d.corners.map(|c| [c[0] as f64, c[1] as f64]));
    truth
        .tags
        .iter()
        .enumerate()
        .filter(|(_, t)| t.corners.iter().all(|c| c[0].is_finite()))
        .map(|(i, t)| (i, dist(quad_centre(&t.corners), dc)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Scores the detections `found` of frame `seed` against its `truth`: `eligible[i]` says
/// whether true tag `i` counts as visible (found or missed); a detection on any true tag
/// with another ID is a wrong ID, one on no true tag a false positive.
pub fn score_frame(
    seed: u64,
    truth: &trax_sim::FrameTruth,
    found: &[trax_tracker::Detection],
    eligible: &[bool],
    params: Params,
    score: &mut Score,
) {
    let mut matched = vec![false; truth.tags.len()];
    for d in found {
        let dc = quad_centre(&d.corners.map(|c| [c[0] as f64, c[1] as f64]));
        let Some((i, dcen)) = nearest_true_tag(truth, d) else {
            score.false_pos += 1;
            continue;
        };
        let t = &truth.tags[i];
        let side = dist(t.corners[0], t.corners[1]);
        if dcen > 0.25 * side {
            if std::env::var("FALSE_POS").is_ok() {
                eprintln!(
                    "false positive: seed {seed} read {} at ({:.0}, {:.0}) area {:.0} bit errors {} hidden corners {:#b} outline {}%; nearest tag {} {dcen:.0} px off (side {side:.0})",
                    d.id, dc[0], dc[1], d.area, d.bit_errors, d.hidden_corners, d.outline_seen, t.id
                );
            }
            score.false_pos += 1;
            continue;
        }
        if t.id != d.id {
            if std::env::var("WRONG").is_ok() {
                eprintln!(
                    "wrong id: seed {seed} true {} read {} bit errors {} side {side:.1} contrast {:.0}",
                    t.id, d.id, d.bit_errors, t.contrast
                );
            }
            score.wrong_id += 1;
            continue;
        }
        let mut e2 = 0.0;
        let mut worst = 0.0f64;
        for c in 0..4 {
            let dd = dist(
                t.corners[c],
                [d.corners[c][0] as f64, d.corners[c][1] as f64],
            );
            e2 += dd * dd;
            worst = worst.max(dd);
        }
        let eligible = eligible[i];
        // A corner a third of a side away is a corner order error, not a fit error.
        if worst > side / 3.0 {
            score.rotated += 1;
            if eligible && side < 60.0 {
                score.small_rotated += 1;
            }
            matched[i] = true;
            continue;
        }
        if eligible && !matched[i] {
            let tc = quad_centre(&t.corners);
            let mut out = 0.0;
            for c in 0..4 {
                let (ox, oy) = (t.corners[c][0] - tc[0], t.corners[c][1] - tc[1]);
                let n = ox.hypot(oy).max(1e-9);
                let (ex, ey) = (
                    d.corners[c][0] as f64 - t.corners[c][0],
                    d.corners[c][1] as f64 - t.corners[c][1],
                );
                out += (ex * ox + ey * oy) / n / 4.0;
            }
            score.outward.push(out);
            score.errors.push((side, (e2 / 4.0).sqrt()));
            score.sq_err += e2;
            score.corners += 4;
            score.found += 1;
            score.contrasts.push(d.contrast);
            if d.contrast < f32::from(params.min_tag_contrast) {
                score.faint += 1;
            }
        }
        matched[i] = true;
    }
    if std::env::var("PERFRAME").is_ok() {
        let n = truth
            .tags
            .iter()
            .enumerate()
            .filter(|(i, _)| matched[*i] && eligible[*i])
            .count();
        eprintln!("frame {seed} matched {n}");
    }
    score.rendered += truth.tags.len();
    for (i, t) in truth.tags.iter().enumerate() {
        if eligible[i] {
            score.eligible += 1;
            let side = dist(t.corners[0], t.corners[1]);
            if side < 60.0 {
                score.small += 1;
            }
            if !matched[i] {
                score.misses.push((seed, t.id, side, t.contrast));
            }
        }
    }
}
