//! Detection of partly covered tags (issue 27) against the simulator's cover truth, shared by
//! the `cover_eval` example and any test that wants it.
//!
//! Frames are [`trax_sim::partial_cover_scene`]s: domain-randomised like the tuning frames of
//! [`super::eval`] (six lighting scenarios), 8 to 16 tags, many of them with a fingertip, a
//! pen or a card's edge over one corner, two corners or a stretch of a side (3-15 % of the
//! paper), some with cells partly hidden. Tags fall into classes by their cover truth
//! ([`trax_sim::TagCover`]), not by what the frame meant to do.
//!
//! Two seed sets, fixed before either was first run: [`CoverSet::Tuning`] to tune on,
//! [`CoverSet::HeldOut`] for reporting only. Their seeds never coincide (for fewer than a
//! million frames a scenario), nor those of [`super::eval`]'s sets.
#![allow(dead_code)]

use trax_sim::cover::OccluderKind;
use trax_sim::{cover_truth, partial_cover_scene, Domain, Renderer, Scenario, TagCover};
use trax_testkit::num::dist;
use trax_tracker::{Detector, GrayView, Limits, Params};

/// Which seeds a cover run draws its frames from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CoverSet {
    /// Frames to tune on.
    Tuning,
    /// Frames kept out of tuning.
    HeldOut,
}

impl CoverSet {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CoverSet::Tuning => "tuning",
            CoverSet::HeldOut => "held_out",
        }
    }
}

/// The seed of frame `k` of `scenario` in `set`. Tuning seeds lie in
/// 40e9..40e9 + 8e9 and held-out seeds from 90e9 up (for k < 10^6), so they never meet.
pub fn cover_seed(set: CoverSet, scenario: Scenario, k: u64) -> u64 {
    match set {
        CoverSet::Tuning => 40_000_000_000 + k * 7_919 + scenario as u64 * 1_000_003,
        CoverSet::HeldOut => 90_000_000_000 + k * 15_485_863 + scenario as u64 * 2_750_159,
    }
}

/// A tag's class by its cover truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Class {
    /// Nothing of its paper hidden.
    Clear,
    /// One or more corners hidden, every cell and the slot visible.
    Corner,
    /// A stretch of the outer outline hidden but no corner, cells and slot visible.
    Edge,
    /// Some cell or the slot at least partly hidden.
    Code,
    /// Only the quiet zone hidden.
    QuietOnly,
}

/// The class of a cover truth.
pub fn class(c: &TagCover) -> Class {
    if c.is_clear() {
        Class::Clear
    } else if c.code_hidden() {
        Class::Code
    } else if c.corners != 0 {
        Class::Corner
    } else if c.border > 0.0 {
        Class::Edge
    } else {
        Class::QuietOnly
    }
}

/// One corner-hidden tag: the kind of its occluder (if planned), its hidden corners, found.
pub type CornerCase = (Option<OccluderKind>, u32, bool);

/// Counts of one cover run.
#[derive(Debug, Default, Clone)]
pub struct CoverScore {
    /// Frames run.
    pub frames: usize,
    /// Eligible tags (in view, contrast >= 10) with a corner hidden and the code visible, and
    /// those of them found (right ID, corners in order).
    pub corner: (usize, usize),
    /// As `corner`, for tags with an edge stretch hidden and no corner.
    pub edge: (usize, usize),
    /// As `corner`, for uncovered tags.
    pub clear: (usize, usize),
    /// Eligible tags with some cell or the slot hidden, those reported (any ID), and those
    /// reported wrongly (another ID, or corners out of order).
    pub code: (usize, usize, usize),
    /// Error of every hidden corner of found corner-hidden tags, px.
    pub hidden_corner_errors: Vec<f64>,
    /// Error of every visible corner of found covered (corner or edge) tags, px.
    pub visible_corner_errors: Vec<f64>,
    /// Largest corner error of any detection with the right ID and corners in order, px.
    pub max_corner_error: f64,
    /// Detections on a true tag with another ID (any class).
    pub wrong_id: usize,
    /// Detections with the right ID but corners out of order (any class).
    pub rotated: usize,
    /// Detections on no true tag.
    pub false_pos: usize,
    /// Per eligible corner-hidden tag: the kind of its occluder (if it was planned), how many
    /// corners are hidden, whether it was found.
    pub corner_cases: Vec<CornerCase>,
}

fn share(p: (usize, usize)) -> f64 {
    p.1 as f64 / p.0.max(1) as f64
}

/// The `q` quantile of `v` (nearest rank below), NaN when empty.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q) as usize]
}

impl CoverScore {
    /// Adds another run's counts.
    pub fn add(&mut self, o: &CoverScore) {
        self.frames += o.frames;
        let add2 = |a: &mut (usize, usize), b: (usize, usize)| {
            a.0 += b.0;
            a.1 += b.1;
        };
        add2(&mut self.corner, o.corner);
        add2(&mut self.edge, o.edge);
        add2(&mut self.clear, o.clear);
        self.code.0 += o.code.0;
        self.code.1 += o.code.1;
        self.code.2 += o.code.2;
        self.hidden_corner_errors
            .extend_from_slice(&o.hidden_corner_errors);
        self.visible_corner_errors
            .extend_from_slice(&o.visible_corner_errors);
        self.max_corner_error = self.max_corner_error.max(o.max_corner_error);
        self.wrong_id += o.wrong_id;
        self.rotated += o.rotated;
        self.false_pos += o.false_pos;
        self.corner_cases.extend_from_slice(&o.corner_cases);
    }

    /// Found shares of corner-hidden tags by occluder kind and by hidden corners, one line.
    pub fn corner_breakdown(&self) -> String {
        let part = |name: &str, f: &dyn Fn(&CornerCase) -> bool| {
            let all: Vec<_> = self.corner_cases.iter().filter(|c| f(c)).collect();
            let ok = all.iter().filter(|c| c.2).count();
            format!("{name} {ok}/{} ({:.3})", all.len(), share((all.len(), ok)))
        };
        [
            part("finger", &|c| c.0 == Some(OccluderKind::Finger)),
            part("pen", &|c| c.0 == Some(OccluderKind::Pen)),
            part("card", &|c| c.0 == Some(OccluderKind::Card)),
            part("1 corner", &|c| c.1 == 1),
            part("2+ corners", &|c| c.1 >= 2),
        ]
        .join("  ")
    }

    /// Found share of corner-hidden tags.
    pub fn corner_rate(&self) -> f64 {
        share(self.corner)
    }
    /// Found share of edge-hidden tags.
    pub fn edge_rate(&self) -> f64 {
        share(self.edge)
    }
    /// Found share of uncovered tags.
    pub fn clear_rate(&self) -> f64 {
        share(self.clear)
    }

    /// One table row.
    pub fn row(&self, name: &str) -> String {
        format!(
            "{:<16} corner {:>4}/{:<4} ({:.3})  edge {:>4}/{:<4} ({:.3})  clear {:>4}/{:<4} ({:.3})  hidden corner err median {:.2} p90 {:.2} px  max err {:.2} px  wrong id {}  rotated {}  false pos {}  code-covered {} reported {} wrong {}",
            name,
            self.corner.1,
            self.corner.0,
            self.corner_rate(),
            self.edge.1,
            self.edge.0,
            self.edge_rate(),
            self.clear.1,
            self.clear.0,
            self.clear_rate(),
            quantile(&self.hidden_corner_errors, 0.5),
            quantile(&self.hidden_corner_errors, 0.9),
            self.max_corner_error,
            self.wrong_id,
            self.rotated,
            self.false_pos,
            self.code.0,
            self.code.1,
            self.code.2,
        )
    }

    /// The figures as one JSON object (NaN as null).
    pub fn json(&self) -> String {
        let num = |v: f64| {
            if v.is_finite() {
                format!("{v:.4}")
            } else {
                "null".to_string()
            }
        };
        format!(
            "{{\"frames\":{},\"corner_tags\":{},\"corner_found\":{},\"corner_rate\":{},\"edge_tags\":{},\"edge_found\":{},\"edge_rate\":{},\"clear_tags\":{},\"clear_found\":{},\"clear_rate\":{},\"hidden_corner_err_median_px\":{},\"hidden_corner_err_p90_px\":{},\"visible_corner_err_median_px\":{},\"max_corner_err_px\":{},\"wrong_id\":{},\"rotated\":{},\"false_pos\":{},\"code_covered\":{},\"code_reported\":{},\"code_wrong\":{}}}",
            self.frames,
            self.corner.0,
            self.corner.1,
            num(self.corner_rate()),
            self.edge.0,
            self.edge.1,
            num(self.edge_rate()),
            self.clear.0,
            self.clear.1,
            num(self.clear_rate()),
            num(quantile(&self.hidden_corner_errors, 0.5)),
            num(quantile(&self.hidden_corner_errors, 0.9)),
            num(quantile(&self.visible_corner_errors, 0.5)),
            num(self.max_corner_error),
            self.wrong_id,
            self.rotated,
            self.false_pos,
            self.code.0,
            self.code.1,
            self.code.2,
        )
    }
}

/// Scores `frames` partial-cover frames of `scenario` from `set` with a [`Detector`] given
/// `params` and the frame's nominal lens (as [`super::eval::evaluate`] runs it).
pub fn evaluate_cover(
    scenario: Scenario,
    set: CoverSet,
    frames: u64,
    params: Params,
) -> CoverScore {
    let (w, h) = (640, 480);
    let domain = Domain::default();
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let mut det = Detector::boxed(w, h, params, Limits::default()).expect("tracker storage");
    let mut score = CoverScore::default();
    for k in 0..frames {
        let seed = cover_seed(set, scenario, k);
        let frame = partial_cover_scene(&domain, seed, scenario, w, h).expect("cover scene");
        let nominal = domain.nominal_camera(&frame.scene, seed);
        det.set_lens(Some(nominal.model()));
        let truth = renderer.render(&frame.scene, seed).expect("render");
        let covers = cover_truth(&frame.scene);
        let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
        if std::env::var_os("MISS").is_some() {
            eprintln!("FRAME {seed}");
        }
        let found = det.detect(&view).expect("detect");
        score.frames += 1;
        let in_view = |c: &[[f64; 2]; 4]| {
            c.iter().all(|p| {
                p[0].is_finite()
                    && p[0] >= 0.0
                    && p[1] >= 0.0
                    && p[0] <= (w - 1) as f64
                    && p[1] <= (h - 1) as f64
            })
        };
        // Per true tag: None, Some(true) found right, Some(false) reported wrongly.
        let mut reported: Vec<Option<bool>> = vec![None; truth.tags.len()];
        for d in found {
            let Some((i, dcen)) = super::eval::nearest_true_tag(&truth, d) else {
                score.false_pos += 1;
                continue;
            };
            let t = &truth.tags[i];
            let side = dist(t.corners[0], t.corners[1]);
            if dcen > 0.25 * side {
                score.false_pos += 1;
                continue;
            }
            if t.id != d.id {
                score.wrong_id += 1;
                reported[i] = Some(false);
                continue;
            }
            let errs: [f64; 4] = core::array::from_fn(|c| {
                dist(
                    t.corners[c],
                    [d.corners[c][0] as f64, d.corners[c][1] as f64],
                )
            });
            let worst = errs.iter().copied().fold(0.0, f64::max);
            if worst > side / 3.0 {
                score.rotated += 1;
                reported[i] = Some(false);
                continue;
            }
            score.max_corner_error = score.max_corner_error.max(worst);
            if worst > 4.0 && std::env::var_os("BIG").is_some() {
                eprintln!(
                    "BIG seed {seed} {} id {} side {side:.1} errs {:.1} {:.1} {:.1} {:.1} covered-corners {:04b} kind {:?} det hidden {:04b} outline {}",
                    scenario.name(), t.id, errs[0], errs[1], errs[2], errs[3],
                    covers[i].corners, frame.plans[i].1.map(|k| k.0), d.hidden_corners, d.outline_seen
                );
            }
            if reported[i].is_none() {
                reported[i] = Some(true);
                let cv = &covers[i];
                if matches!(class(cv), Class::Corner | Class::Edge)
                    && t.contrast >= 10.0
                    && in_view(&t.corners)
                {
                    for (c, e) in errs.iter().enumerate() {
                        if cv.corners >> c & 1 == 1 {
                            score.hidden_corner_errors.push(*e);
                        } else {
                            score.visible_corner_errors.push(*e);
                        }
                    }
                }
            }
        }
        for (i, t) in truth.tags.iter().enumerate() {
            if !(t.contrast >= 10.0 && in_view(&t.corners)) {
                continue;
            }
            let ok = reported[i] == Some(true);
            let bump = |p: &mut (usize, usize)| {
                p.0 += 1;
                p.1 += ok as usize;
            };
            match class(&covers[i]) {
                Class::Clear => bump(&mut score.clear),
                Class::Corner => {
                    bump(&mut score.corner);
                    let kind = frame.plans[i].1.map(|k| k.0);
                    if !ok {
                        if let Some(dir) = std::env::var_os("MISS") {
                            let png = std::path::Path::new(&dir).join(format!("{seed}.png"));
                            let _ = image::GrayImage::from_raw(
                                w as u32,
                                h as u32,
                                renderer.pixels().to_vec(),
                            )
                            .map(|im| im.save(&png));
                            let [cx, cy] = trax_model::tag::centre(
                                &t.corners.map(|p| [p[0] as f32, p[1] as f32]),
                            );
                            eprintln!(
                                "MISS seed {seed} {} id {} at ({cx:.0}, {cy:.0}) side {:.1} kind {kind:?} corners {:04b} reported {:?}",
                                scenario.name(), t.id, dist(t.corners[0], t.corners[1]), covers[i].corners, reported[i]
                            );
                            let rough: [[f32; 2]; 4] =
                                t.corners.map(|p| [p[0] as f32, p[1] as f32]);
                            let why = match det.read_through_cover(&view, &rough) {
                                Ok(v) if v.detection.id == t.id => "reads".to_string(),
                                Ok(v) => format!("reads as {}", v.detection.id),
                                Err(e) => e.to_string(),
                            };
                            eprintln!("ORACLE {why}");
                        }
                    }
                    score
                        .corner_cases
                        .push((kind, covers[i].hidden_corners(), ok));
                }
                Class::Edge => bump(&mut score.edge),
                Class::Code => {
                    score.code.0 += 1;
                    score.code.1 += reported[i].is_some() as usize;
                    score.code.2 += (reported[i] == Some(false)) as usize;
                }
                Class::QuietOnly => {}
            }
        }
    }
    score
}
