//! Detection quality on the simulator's six scenarios, against its ground truth.
//!
//! Counts, per scenario: tags found among those not washed out (contrast >= 10, fully
//! visible), misidentified tags (corners on a true tag but another ID), false positives
//! (a detection on no true tag), and the RMS corner error in pixels.

use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::{Detector, GrayView, Limits, Params};

/// Results of one evaluation run.
#[derive(Debug, Default, Clone, Copy)]
pub struct Score {
    pub eligible: usize,
    pub found: usize,
    pub wrong_id: usize,
    pub false_pos: usize,
    pub sq_err: f64,
    pub corners: usize,
}

impl Score {
    fn rate(&self) -> f64 {
        self.found as f64 / self.eligible.max(1) as f64
    }
    fn rmse(&self) -> f64 {
        (self.sq_err / self.corners.max(1) as f64).sqrt()
    }
    fn add(&mut self, o: &Score) {
        self.eligible += o.eligible;
        self.found += o.found;
        self.wrong_id += o.wrong_id;
        self.false_pos += o.false_pos;
        self.sq_err += o.sq_err;
        self.corners += o.corners;
    }
}

fn evaluate(scenario: Scenario, frames: u64, params: Params) -> Score {
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).unwrap();
    let mut det = Detector::new(w, h, params, Limits::default());
    let mut score = Score::default();
    for k in 0..frames {
        let seed = 1000 + k * 7919 + scenario as u64 * 104729;
        let scene = Scene::random(seed, scenario, 16, w, h).unwrap();
        let truth = renderer.render(&scene, seed).unwrap();
        let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
        let found = det.detect(&view).unwrap();
        let mut matched = vec![false; truth.tags.len()];
        for d in found {
            // The true tag whose centre is nearest the detection's centre.
            let dc = centre(&d.corners.map(|c| [c[0] as f64, c[1] as f64]));
            let best = truth
                .tags
                .iter()
                .enumerate()
                .filter(|(_, t)| t.corners.iter().all(|c| c[0].is_finite()))
                .map(|(i, t)| (i, dist(centre(&t.corners), dc)))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((i, dcen)) = best else {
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
                continue;
            }
            let mut e2 = 0.0;
            for c in 0..4 {
                let dd = dist(
                    t.corners[c],
                    [d.corners[c][0] as f64, d.corners[c][1] as f64],
                );
                e2 += dd * dd;
            }
            if t.visible >= 0.999 && t.contrast >= 10.0 && !matched[i] {
                score.sq_err += e2;
                score.corners += 4;
                score.found += 1;
            }
            matched[i] = true;
        }
        score.eligible += truth
            .tags
            .iter()
            .filter(|t| t.visible >= 0.999 && t.contrast >= 10.0)
            .count();
    }
    score
}

fn centre(c: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4.0,
        (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4.0,
    ]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Issue 3's targets: >= 0.98 overall and >= 0.95 in every scenario, no misidentified tag,
/// no false positive, corner RMSE <= 0.25 px.
#[test]
fn six_scenarios_meet_the_detection_targets() {
    let frames = 6;
    let mut total = Score::default();
    let mut report = String::new();
    for s in Scenario::ALL {
        let sc = evaluate(s, frames, Params::default());
        report += &format!(
            "{:<16} found {:>3}/{:<3} ({:.3})  wrong id {}  false pos {}  corner rmse {:.3} px\n",
            s.name(),
            sc.found,
            sc.eligible,
            sc.rate(),
            sc.wrong_id,
            sc.false_pos,
            sc.rmse()
        );
        total.add(&sc);
    }
    report += &format!(
        "{:<16} found {:>3}/{:<3} ({:.3})  wrong id {}  false pos {}  corner rmse {:.3} px\n",
        "all",
        total.found,
        total.eligible,
        total.rate(),
        total.wrong_id,
        total.false_pos,
        total.rmse()
    );
    println!("{report}");
    for s in Scenario::ALL {
        let sc = evaluate(s, frames, Params::default());
        assert!(
            sc.rate() >= 0.95,
            "{}: detection {:.3}\n{report}",
            s.name(),
            sc.rate()
        );
    }
    assert!(
        total.rate() >= 0.98,
        "overall detection {:.3}\n{report}",
        total.rate()
    );
    assert_eq!(total.wrong_id, 0, "misidentified tags\n{report}");
    assert_eq!(total.false_pos, 0, "false positives\n{report}");
    assert!(
        total.rmse() <= 0.25,
        "corner rmse {:.3}\n{report}",
        total.rmse()
    );
}

#[test]
fn tag_free_textured_frames_give_no_detections() {
    let (w, h) = (640, 480);
    let mut renderer = Renderer::new(w, h).unwrap();
    let mut det = Detector::new(w, h, Params::default(), Limits::default());
    let mut false_pos = 0;
    let mut frames = 0;
    for s in Scenario::ALL {
        for k in 0..4u64 {
            let seed = 77 + k * 31 + s as u64 * 1009;
            let mut scene = Scene::random(seed, s, 4, w, h).unwrap();
            scene.tags.clear();
            renderer.render(&scene, seed).unwrap();
            let view = GrayView::grey(renderer.pixels(), w, h).unwrap();
            false_pos += det.detect(&view).unwrap().len();
            frames += 1;
        }
    }
    assert_eq!(
        false_pos, 0,
        "{false_pos} false detections on {frames} tag-free frames"
    );
}
