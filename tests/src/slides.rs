//! Cards slid by a fingertip, through the daemon and the wire: the sequence measurement of
//! issue 27 ("a card under a finger stays seen").
//!
//! One sequence per (seed, lighting scenario): [`trax_sim::SlideSequence::random`] draws the
//! room (lens, tone curve, noise, light of the scenario), 3 to 6 cards and 3 to 5 pushes of
//! one or two cards by a fingertip (100-300 mm, up to 300 mm/s, min-jerk, turning up to 30
//! degrees, the finger resting on the card after the stop). The cards get track IDs 4, 5,
//! ... (the dictionary has 13 codes and 0-2 mark the board), and the three board tags 0, 1
//! and 2 are laid where the camera sees them and no card ever passes ([`plan`]), so that the
//! daemon knows the table and reports planar poses. Everything lies still for
//! [`SETTLE_S`] before the sequence's own time 0: the tags settle into tracks first.
//!
//! The real daemon ([`traxbox::daemon::Daemon`], default profile but the lens the simulator
//! renders with, as in tests/tests/cover_sequence.rs: a 1-2 % calibration error,
//! [`trax_sim::Domain::nominal_camera`], moves planar poses by millimetres on a large board
//! and would swamp the 1 mm figure) tracks every frame at 30 fps
//! and writes its packets to a file, which the wire crate's streaming decoder reads back as
//! a host would. [`Score`] compares every decoded Frame with the simulator's truth (see its
//! fields for the definitions).
//!
//! Two seed sets, fixed before the first run ([`SeedSet::seed`]): `tuning` to look at and
//! fix faults on, `held_out` to report once.

use crate::e2e::SimFrames;
use serde::Serialize;
use std::collections::BTreeMap;
use trax_model::BoardOnTable;
use trax_sim::scene::{squares_overlap, Scenario, TagPlacement};
use trax_sim::{FrameTruth, Planar, SimSource, SlideSequence};
use trax_tracker::source::FrameSource;
use trax_wire::{Decoder, Msg, TagState};
use traxbox::daemon::{Daemon, Options, Step};

/// Frames per second of the rendered sequences.
pub const FPS: f64 = 30.0;
/// Seconds everything lies still before the sequence's time 0 (tracks confirmed, the table
/// known).
pub const SETTLE_S: f64 = 1.0;
/// Frame size.
pub const SIZE: (usize, usize) = (640, 480);
/// A slide frame counts as followed when the Seen pose is this close to the truth of the
/// frame or of the one before (issue 27: 3 mm, one frame of lag).
pub const FOLLOW_MM: f64 = 3.0;
/// 0.5 s after a stop the Seen pose must be this close (issue 27: 1 mm).
pub const STOP_MM: f64 = 1.0;
/// When after the stop that is checked, s.
pub const STOP_AFTER_S: f64 = 0.5;
/// A reported pose farther than this from its card is stale (or, far from every card of
/// its ID, a phantom), mm.
pub const STALE_MM: f64 = 10.0;
/// A card whose paper and ink are closer than this many grey levels in the noise-free
/// render is washed out (a lamp's hot spot): its frames are not slide or resting frames.
pub const WASHED_OUT: f64 = 10.0;
/// First ID given to the sequence's cards.
pub const FIRST_CARD_ID: u16 = 4;
/// Gap kept between a board tag's paper and any card at any time, mm.
const BOARD_GAP_MM: f64 = 8.0;
/// Pixels kept free around a board tag's paper.
const VIEW_MARGIN_PX: f64 = 4.0;

/// The two seed sets, written down before the first run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeedSet {
    /// Seeds to look at and fix faults on: `27_000 + 101 k + 10_007 s`.
    Tuning,
    /// Seeds to report, run once at the end: `2_700_000_019 + 1_000_003 k + 77_773 s`.
    HeldOut,
}

impl SeedSet {
    /// Seed of sequence `k` (from 0) under scenario `s` (its index in `Scenario::ALL`).
    pub fn seed(self, scenario: Scenario, k: u64) -> u64 {
        let s = Scenario::ALL
            .iter()
            .position(|&x| x == scenario)
            .unwrap_or(0) as u64;
        match self {
            SeedSet::Tuning => 27_000 + 101 * k + 10_007 * s,
            SeedSet::HeldOut => 2_700_000_019 + 1_000_003 * k + 77_773 * s,
        }
    }

    /// The name on the command line: `tuning` or `held_out`.
    pub fn name(self) -> &'static str {
        match self {
            SeedSet::Tuning => "tuning",
            SeedSet::HeldOut => "held_out",
        }
    }

    /// The set named `name` (`tuning`, `held_out` or `held-out`).
    pub fn from_name(name: &str) -> Option<SeedSet> {
        match name {
            "tuning" => Some(SeedSet::Tuning),
            "held_out" | "held-out" => Some(SeedSet::HeldOut),
            _ => None,
        }
    }

    /// The set and the sequence count of a measuring tool's command line `SET N ...`
    /// (`args` without the program name); an error that shows `usage` otherwise.
    pub fn from_args(args: &[String], usage: &str) -> anyhow::Result<(SeedSet, u64)> {
        let set = args
            .first()
            .and_then(|a| SeedSet::from_name(a))
            .ok_or_else(|| anyhow::anyhow!("{usage}"))?;
        let n: u64 = args
            .get(1)
            .and_then(|a| a.parse().ok())
            .ok_or_else(|| anyhow::anyhow!("{usage}"))?;
        Ok((set, n))
    }
}

/// A sequence ready to render: the slide sequence with its cards renumbered and the board
/// tags added after them (scene order: the cards, then board tags 0, 1, 2).
#[derive(Debug, Clone)]
pub struct Plan {
    /// The seed.
    pub seed: u64,
    /// The lighting.
    pub scenario: Scenario,
    /// The sequence, board tags included in its scene.
    pub seq: SlideSequence,
    /// Number of cards (the first tags of the scene).
    pub cards: usize,
    /// Frames to render: the settling time and the sequence.
    pub frames: u64,
}

impl Plan {
    /// Sequence time of frame `f`, s (negative while settling).
    pub fn time(&self, f: u64) -> f64 {
        f as f64 / FPS - SETTLE_S
    }

    /// Board frame of the table (from the truth of the board tags).
    pub fn board(&self) -> Option<BoardOnTable<f64>> {
        let t = &self.seq.scene.tags;
        let ul = t.get(self.cards)?;
        let ur = t.get(self.cards + 1)?;
        BoardOnTable::from_tags([ul.x_mm, ul.y_mm], [ur.x_mm, ur.y_mm])
    }
}

fn paper_in_view(seq: &SlideSequence, t: &TagPlacement) -> bool {
    let (camera, placement) = (&seq.scene.camera, &seq.scene.placement);
    let h = trax_sim::tag::PAPER_HALF_FRACTION * t.size_mm;
    let m = VIEW_MARGIN_PX;
    [[-h, -h], [h, -h], [h, h], [-h, h]].iter().all(|p| {
        let w = t.to_world([p[0], p[1], 0.0]);
        camera
            .project(placement.to_camera(w))
            .is_some_and(|[u, v]| {
                u >= m
                    && v >= m
                    && u <= camera.width as f64 - 1.0 - m
                    && v <= camera.height as f64 - 1.0 - m
            })
    })
}

/// Every pose a card takes in `seq` (its first pose, 41 points along each push).
fn card_poses(seq: &SlideSequence, cards: usize) -> Vec<TagPlacement> {
    let mut out: Vec<TagPlacement> = seq.scene.tags[..cards].to_vec();
    for (i, s) in &seq.slides {
        for k in 0..=40 {
            let p: Planar = s.pose_at(s.start_s + s.duration_s * k as f64 / 40.0);
            let mut t = seq.scene.tags[*i];
            t.x_mm = p.x_mm;
            t.y_mm = p.y_mm;
            t.theta_deg = p.theta_deg;
            out.push(t);
        }
    }
    out
}

/// The sequence of `seed` under `scenario` with the board tags laid out of every card's
/// way, or `None` when the sequence has no push or no such place is in view (the seed is
/// skipped, and counted).
pub fn plan(seed: u64, scenario: Scenario) -> Option<Plan> {
    let mut seq = SlideSequence::random(seed, scenario, SIZE.0, SIZE.1).ok()?;
    if seq.slides.is_empty() {
        return None;
    }
    let cards = seq.scene.tags.len();
    for (k, t) in seq.scene.tags.iter_mut().enumerate() {
        t.id = FIRST_CARD_ID + k as u16;
    }
    let poses = card_poses(&seq, cards);
    let size = seq.scene.tags[0].size_mm;
    // Places in view and clear of the cards: a grid over the image.
    let (w, h) = (SIZE.0 as f64, SIZE.1 as f64);
    let mut spots: Vec<[f64; 2]> = Vec::new();
    for i in 0..=12 {
        for j in 0..=9 {
            let (u, v) = (w * i as f64 / 12.0, h * j as f64 / 9.0);
            let Some(p) =
                trax_sim::scene::pixel_on_table(&seq.scene.camera, &seq.scene.placement, u, v)
            else {
                continue;
            };
            let mut t = TagPlacement::new(0, p[0], p[1], 0.0);
            t.size_mm = size;
            if paper_in_view(&seq, &t)
                && poses.iter().all(|c| !squares_overlap(c, &t, BOARD_GAP_MM))
            {
                spots.push(p);
            }
        }
    }
    // Three of them (upper-left, upper-right, lower-right: the lower-right on the board's
    // +y side, clockwise from UL -> UR in table axes), the largest triangle.
    let mut best: Option<(f64, [usize; 3])> = None;
    for a in 0..spots.len() {
        for b in 0..spots.len() {
            for c in 0..spots.len() {
                let (p, q, r) = (spots[a], spots[b], spots[c]);
                let ab = [q[0] - p[0], q[1] - p[1]];
                let ac = [r[0] - p[0], r[1] - p[1]];
                let cross = ab[0] * ac[1] - ab[1] * ac[0];
                let far = |x: [f64; 2], y: [f64; 2]| (x[0] - y[0]).hypot(x[1] - y[1]) >= 100.0;
                if cross < 0.0 && far(p, q) && far(q, r) && far(p, r) {
                    let area = -cross;
                    if best.is_none_or(|(ba, _)| area > ba) {
                        best = Some((area, [a, b, c]));
                    }
                }
            }
        }
    }
    let (_, [a, b, c]) = best?;
    let (ul, ur) = (spots[a], spots[b]);
    let yaw = (ur[1] - ul[1]).atan2(ur[0] - ul[0]).to_degrees();
    for (id, k) in [(0u16, a), (1, b), (2, c)] {
        let mut t = TagPlacement::new(id, spots[k][0], spots[k][1], yaw);
        t.size_mm = size;
        seq.scene.tags.push(t);
    }
    let frames = ((SETTLE_S + seq.duration_s) * FPS).ceil() as u64;
    Some(Plan {
        seed,
        scenario,
        seq,
        cards,
        frames,
    })
}

/// Runs the daemon over `plan` with `profile` (its camera intrinsics set to the lens the
/// simulator renders with: a perfect calibration); returns the decoded Frames and each
/// frame's truth.
pub fn run(
    plan: &Plan,
    profile: &board_config::Profile,
) -> anyhow::Result<(Vec<trax_wire::Frame>, Vec<FrameTruth>)> {
    let mut profile = profile.clone();
    crate::e2e::set_exact_lens(&mut profile, &plan.seq.scene.camera);
    let seq = plan.seq.clone();
    let script: trax_sim::source::Script = Box::new(move |f, scene| {
        *scene = seq.scene_at(f as f64 / FPS - SETTLE_S);
    });
    let mut src = SimFrames(
        SimSource::new(plan.seq.scene.clone(), plan.seed)?
            .with_script(script)
            .with_limit(plan.frames),
    );
    let path = std::env::temp_dir().join(format!(
        "traxbox-slides-{}-{}-{}-{:?}.bin",
        plan.seed,
        plan.scenario.name(),
        std::process::id(),
        std::thread::current().id()
    ));
    let sink: traxbox::spec::SinkSpec = format!("file:{}", path.display())
        .parse()
        .map_err(|e| anyhow::anyhow!("file sink spec: {e:?}"))?;
    let link = traxbox::sink::open(&sink, 115_200)?;
    let mut daemon = Daemon::new(&profile, src.size(), link, Options::default())?;
    let mut truths = Vec::new();
    while daemon.step(&mut src)? != Step::End {
        truths.push(src.0.last_truth().clone());
    }
    let _summary = daemon.finish();
    let bytes = std::fs::read(&path)?;
    let _ = std::fs::remove_file(&path);
    let mut dec = Decoder::new();
    let mut got = Vec::new();
    for &b in &bytes {
        match dec.push(b) {
            Some(Ok(Msg::Frame(f))) => got.push(f),
            Some(Ok(_)) | None => {}
            Some(Err(e)) => anyhow::bail!("the daemon wrote a bad packet: {e:?}"),
        }
    }
    Ok((got, truths))
}

/// One event worth a look: where, what the truth was and what was reported.
#[derive(Debug, Clone, Serialize)]
pub struct Fault {
    /// `phantom`, `wrong_id`, `stale` (the first of a run), `stop_missed`.
    pub kind: String,
    /// Seed and scenario of the sequence.
    pub seed: u64,
    /// Scenario name.
    pub scenario: String,
    /// Frame (sequence time is `frame / 30 - 1` s).
    pub frame: u64,
    /// The tag ID reported (or expected).
    pub id: u16,
    /// Truth (board mm) of the nearest card of that ID, if any.
    pub truth_mm: Option<[f64; 2]>,
    /// Reported pose (board mm) and state, if any.
    pub report_mm: Option<[f64; 2]>,
    /// Reported state.
    pub state: Option<String>,
}

/// Counts over sequences; merge with [`Score::add`].
#[derive(Debug, Clone, Default, Serialize)]
pub struct Score {
    /// Sequences run.
    pub sequences: usize,
    /// Seeds skipped (no push, or no place for the board tags in view).
    pub skipped: usize,
    /// Frames rendered.
    pub frames: usize,
    /// Pushes.
    pub slides: usize,
    /// Slide frames: a slid card while it moves (sequence time strictly between the push's
    /// start and stop), one per card and frame.
    pub slide_frames: usize,
    /// Frames of moving cards left out of `slide_frames`: washed out ([`WASHED_OUT`]).
    pub slide_washed_out: usize,
    /// Slide frames whose card was reported Seen within [`FOLLOW_MM`] of its truth at that
    /// frame or at the one before.
    pub slide_followed: usize,
    /// State of the card's nearest report in slide frames: Seen (at any distance).
    pub slide_seen: usize,
    /// ... Occluded.
    pub slide_occluded: usize,
    /// ... InHand.
    pub slide_in_hand: usize,
    /// ... Lifted.
    pub slide_lifted: usize,
    /// ... not reported.
    pub slide_missing: usize,
    /// Pushes whose card, [`STOP_AFTER_S`] after the stop, was reported Seen within
    /// [`STOP_MM`].
    pub stops_within: usize,
    /// Pushes whose finger still rested on the card then (rest longer than 0.5 s).
    pub stops_finger_down: usize,
    /// Of those, the ones within [`STOP_MM`] and Seen.
    pub stops_finger_down_within: usize,
    /// Frames of slid cards from the first finger's arrival on them to the end.
    pub slid_card_frames: usize,
    /// Of those, frames where the card's report (Seen or Occluded) is more than
    /// [`STALE_MM`] from the card: a stale pose presented as the card's.
    pub stale: usize,
    /// Of those, frames where the card is reported InHand (a stale pose flagged as stale).
    pub in_hand: usize,
    /// Of those, frames where the card is not reported at all.
    pub unreported: usize,
    /// Longest run of stale frames of one card.
    pub longest_stale_frames: usize,
    /// Seen or Occluded reports more than [`STALE_MM`] from every card of their ID, not
    /// counted as the stale report of a slid card (a second track, a tag where none is).
    pub phantoms: usize,
    /// Seen reports more than [`STALE_MM`] from every card of their ID but within it of a
    /// card of another ID (a card read as another).
    pub wrong_ids: usize,
    /// Frames where one card had two reports.
    pub doubled: usize,
    /// Frames (after settling) where a resting card (not moving, no finger on it) was
    /// checked, and how many of those were Seen within [`STOP_MM`]: the still floor.
    pub rest_frames: usize,
    /// Resting frames Seen within [`STOP_MM`].
    pub rest_within: usize,
    /// Errors of Seen reports in slide frames (mm, against the same frame's truth).
    #[serde(skip)]
    pub slide_err_mm: Vec<f64>,
    /// Errors of Seen reports of resting cards, mm.
    #[serde(skip)]
    pub rest_err_mm: Vec<f64>,
    /// Some faults to look at (at most a few per kind and sequence).
    pub faults: Vec<Fault>,
}

fn share(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        a as f64 / b as f64
    }
}

fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

impl Score {
    /// Adds `o`'s counts to these.
    pub fn add(&mut self, o: &Score) {
        self.sequences += o.sequences;
        self.skipped += o.skipped;
        self.frames += o.frames;
        self.slides += o.slides;
        self.slide_frames += o.slide_frames;
        self.slide_washed_out += o.slide_washed_out;
        self.slide_followed += o.slide_followed;
        self.slide_seen += o.slide_seen;
        self.slide_occluded += o.slide_occluded;
        self.slide_in_hand += o.slide_in_hand;
        self.slide_lifted += o.slide_lifted;
        self.slide_missing += o.slide_missing;
        self.stops_within += o.stops_within;
        self.stops_finger_down += o.stops_finger_down;
        self.stops_finger_down_within += o.stops_finger_down_within;
        self.slid_card_frames += o.slid_card_frames;
        self.stale += o.stale;
        self.in_hand += o.in_hand;
        self.unreported += o.unreported;
        self.longest_stale_frames = self.longest_stale_frames.max(o.longest_stale_frames);
        self.phantoms += o.phantoms;
        self.wrong_ids += o.wrong_ids;
        self.doubled += o.doubled;
        self.rest_frames += o.rest_frames;
        self.rest_within += o.rest_within;
        self.slide_err_mm.extend_from_slice(&o.slide_err_mm);
        self.rest_err_mm.extend_from_slice(&o.rest_err_mm);
        self.faults.extend(o.faults.iter().cloned());
    }

    /// Share of slide frames followed (issue 27: >= 0.9).
    pub fn followed_share(&self) -> f64 {
        share(self.slide_followed, self.slide_frames)
    }

    /// Share of stops within [`STOP_MM`] after [`STOP_AFTER_S`] (issue 27: all, under the
    /// finger).
    pub fn stop_share(&self) -> f64 {
        share(self.stops_within, self.slides)
    }

    /// Share of the slid cards' frames with a stale pose (issue 27: <= 0.02).
    pub fn stale_share(&self) -> f64 {
        share(self.stale, self.slid_card_frames)
    }

    /// The figures as JSON (the counts, shares and error quantiles).
    pub fn json(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(m) = v.as_object_mut() {
            m.insert("followed_share".into(), self.followed_share().into());
            m.insert("stop_share".into(), self.stop_share().into());
            m.insert("stale_share".into(), self.stale_share().into());
            m.insert(
                "slide_err_median_mm".into(),
                quantile(&self.slide_err_mm, 0.5).into(),
            );
            m.insert(
                "slide_err_p90_mm".into(),
                quantile(&self.slide_err_mm, 0.9).into(),
            );
            m.insert(
                "rest_err_median_mm".into(),
                quantile(&self.rest_err_mm, 0.5).into(),
            );
        }
        v
    }

    /// A few lines for a person.
    pub fn summary(&self) -> String {
        format!(
            "{} sequences ({} skipped), {} frames, {} pushes\n\
             slide frames followed (Seen within {FOLLOW_MM} mm, 1 frame lag): {}/{} = {:.3} ({} washed out left out) \
             [Seen {}, Occluded {}, InHand {}, Lifted {}, unreported {}]; Seen error median {:.2} mm, p90 {:.2} mm\n\
             stops Seen within {STOP_MM} mm {STOP_AFTER_S} s after: {}/{} = {:.3} (finger still down: {}/{})\n\
             stale pose > {STALE_MM} mm: {}/{} = {:.4} of the slid cards' frames (longest {} frames); InHand {}, unreported {}\n\
             phantoms {}, wrong IDs {}, frames with a card reported twice {}\n\
             resting cards Seen within {STOP_MM} mm: {}/{} = {:.3} (median {:.2} mm)",
            self.sequences,
            self.skipped,
            self.frames,
            self.slides,
            self.slide_followed,
            self.slide_frames,
            self.followed_share(),
            self.slide_washed_out,
            self.slide_seen,
            self.slide_occluded,
            self.slide_in_hand,
            self.slide_lifted,
            self.slide_missing,
            quantile(&self.slide_err_mm, 0.5),
            quantile(&self.slide_err_mm, 0.9),
            self.stops_within,
            self.slides,
            self.stop_share(),
            self.stops_finger_down_within,
            self.stops_finger_down,
            self.stale,
            self.slid_card_frames,
            self.stale_share(),
            self.longest_stale_frames,
            self.in_hand,
            self.unreported,
            self.phantoms,
            self.wrong_ids,
            self.doubled,
            self.rest_within,
            self.rest_frames,
            share(self.rest_within, self.rest_frames),
            quantile(&self.rest_err_mm, 0.5),
        )
    }
}

fn state_name(s: TagState) -> String {
    format!("{s:?}")
}

/// Scores the decoded frames `got` of `plan` against `truths`.
pub fn score(plan: &Plan, got: &[trax_wire::Frame], truths: &[FrameTruth]) -> Score {
    let mut sc = Score {
        sequences: 1,
        frames: truths.len(),
        slides: plan.seq.slides.len(),
        ..Score::default()
    };
    let Some(board) = plan.board() else {
        return sc;
    };
    let settle = (SETTLE_S * FPS).round() as u64;
    let to_board = |p: Planar| board.to_board([p.x_mm, p.y_mm]);
    let dist = |a: [f64; 2], b: [f32; 2]| (a[0] - b[0] as f64).hypot(a[1] - b[1] as f64);
    let slid: Vec<usize> = (0..plan.cards)
        .filter(|i| plan.seq.slides.iter().any(|(j, _)| j == i))
        .collect();
    let first_finger = |i: usize| {
        plan.seq
            .slides
            .iter()
            .filter(|(j, _)| *j == i)
            .map(|(_, s)| s.finger_from_s())
            .fold(f64::INFINITY, f64::min)
    };
    let mut run_len: BTreeMap<usize, usize> = BTreeMap::new();
    let mut faults_of: BTreeMap<&'static str, usize> = BTreeMap::new();
    let mut fault = |sc: &mut Score, kind: &'static str, f: u64, id, truth, rep, state| {
        let n = faults_of.entry(kind).or_insert(0);
        *n += 1;
        if *n <= 3 {
            sc.faults.push(Fault {
                kind: kind.into(),
                seed: plan.seed,
                scenario: plan.scenario.name().into(),
                frame: f,
                id,
                truth_mm: truth,
                report_mm: rep,
                state,
            });
        }
    };
    let stop_frames: Vec<(usize, u64, bool)> = plan
        .seq
        .slides
        .iter()
        .map(|(i, s)| {
            let t = s.stop_s() + STOP_AFTER_S;
            (
                *i,
                ((t + SETTLE_S) * FPS).round() as u64,
                s.hold_s > STOP_AFTER_S,
            )
        })
        .collect();
    for frame in got {
        let f = frame.seq as u64;
        let Some(truth) = truths.get(f as usize) else {
            continue;
        };
        if f < settle || truth.tags.len() != plan.seq.scene.tags.len() {
            continue;
        }
        let t = plan.time(f);
        let place: Vec<[f64; 2]> = truth.tags.iter().map(|x| to_board(x.planar)).collect();
        let prev: Vec<[f64; 2]> = truths
            .get(f as usize - 1)
            .map(|p| p.tags.iter().map(|x| to_board(x.planar)).collect())
            .unwrap_or_else(|| place.clone());
        // The report of scene tag i: the nearest entry of its ID with a planar pose.
        let entries_of = |i: usize| {
            frame
                .tags
                .iter()
                .filter(|e| e.id as u16 == truth.tags[i].id)
                .filter_map(|e| e.planar.map(|p| (e, p.mm())))
                .collect::<Vec<_>>()
        };
        let nearest = |i: usize| {
            entries_of(i)
                .into_iter()
                .map(|(e, p)| (e.state, p, dist(place[i], p)))
                .min_by(|a, b| a.2.total_cmp(&b.2))
        };
        for i in 0..plan.cards {
            let n = entries_of(i).len();
            sc.doubled += (n >= 2) as usize;
            let moving = plan
                .seq
                .slides
                .iter()
                .any(|(j, s)| *j == i && t > s.start_s && t < s.stop_s());
            let fingered = plan
                .seq
                .slides
                .iter()
                .any(|(j, s)| *j == i && s.finger_at(t).is_some());
            let rep = nearest(i);
            let washed = truth.tags[i].contrast < WASHED_OUT;
            if moving && washed {
                sc.slide_washed_out += 1;
            } else if moving {
                sc.slide_frames += 1;
                match rep {
                    None => sc.slide_missing += 1,
                    Some((state, p, d)) => {
                        match state {
                            TagState::Seen => sc.slide_seen += 1,
                            TagState::Occluded => sc.slide_occluded += 1,
                            TagState::InHand => sc.slide_in_hand += 1,
                            TagState::Lifted => sc.slide_lifted += 1,
                        }
                        if state == TagState::Seen {
                            sc.slide_err_mm.push(d);
                            if d.min(dist(prev[i], p)) <= FOLLOW_MM {
                                sc.slide_followed += 1;
                            }
                        }
                    }
                }
            } else if !fingered && !washed {
                sc.rest_frames += 1;
                if let Some((TagState::Seen, _, d)) = rep {
                    sc.rest_err_mm.push(d);
                    sc.rest_within += (d <= STOP_MM) as usize;
                }
            }
            if slid.contains(&i) && t >= first_finger(i) {
                sc.slid_card_frames += 1;
                let stale = match rep {
                    None => {
                        sc.unreported += 1;
                        false
                    }
                    Some((TagState::InHand, _, _)) => {
                        sc.in_hand += 1;
                        false
                    }
                    Some((TagState::Seen | TagState::Occluded, _, d)) => d > STALE_MM,
                    Some((TagState::Lifted, _, _)) => false,
                };
                let r = run_len.entry(i).or_insert(0);
                if stale {
                    sc.stale += 1;
                    *r += 1;
                    sc.longest_stale_frames = sc.longest_stale_frames.max(*r);
                    if *r == 1 {
                        let (state, p, _) = rep.unwrap_or((TagState::Seen, [0.0; 2], 0.0));
                        let rep_mm = Some([p[0] as f64, p[1] as f64]);
                        let id = truth.tags[i].id;
                        fault(
                            &mut sc,
                            "stale",
                            f,
                            id,
                            Some(place[i]),
                            rep_mm,
                            Some(state_name(state)),
                        );
                    }
                } else {
                    *r = 0;
                }
            }
        }
        for &(i, sf, down) in &stop_frames {
            if sf != f {
                continue;
            }
            let ok = matches!(nearest(i), Some((TagState::Seen, _, d)) if d <= STOP_MM);
            sc.stops_within += ok as usize;
            sc.stops_finger_down += down as usize;
            sc.stops_finger_down_within += (down && ok) as usize;
            if !ok {
                let rep = nearest(i);
                fault(
                    &mut sc,
                    "stop_missed",
                    f,
                    truth.tags[i].id,
                    Some(place[i]),
                    rep.map(|(_, p, _)| [p[0] as f64, p[1] as f64]),
                    rep.map(|(s, _, _)| state_name(s)),
                );
            }
        }
        // Phantoms and wrong IDs: every Seen or Occluded entry near a card of its ID, or the
        // nearest report of a slid card (counted as stale above).
        for e in &frame.tags {
            if !matches!(e.state, TagState::Seen | TagState::Occluded) {
                continue;
            }
            let Some(p) = e.planar.map(|p| p.mm()) else {
                continue;
            };
            let own: Vec<usize> = (0..truth.tags.len())
                .filter(|&i| truth.tags[i].id == e.id as u16)
                .collect();
            if own.iter().any(|&i| dist(place[i], p) <= STALE_MM) {
                continue;
            }
            let stale_of_slid = own
                .iter()
                .any(|&i| slid.contains(&i) && nearest(i).is_some_and(|(_, q, _)| q == p));
            if stale_of_slid {
                continue;
            }
            let other = (0..truth.tags.len())
                .filter(|_| e.state == TagState::Seen)
                .find(|&i| dist(place[i], p) <= STALE_MM);
            let rep_mm = Some([p[0] as f64, p[1] as f64]);
            if let Some(o) = other {
                sc.wrong_ids += 1;
                fault(
                    &mut sc,
                    "wrong_id",
                    f,
                    e.id as u16,
                    Some(place[o]),
                    rep_mm,
                    Some(state_name(e.state)),
                );
            } else {
                sc.phantoms += 1;
                let near = own.first().map(|&i| place[i]);
                fault(
                    &mut sc,
                    "phantom",
                    f,
                    e.id as u16,
                    near,
                    rep_mm,
                    Some(state_name(e.state)),
                );
            }
        }
    }
    sc
}

/// Plans, runs and scores the sequence of `seed` under `scenario`; a seed without a plan
/// counts as skipped.
pub fn measure(
    seed: u64,
    scenario: Scenario,
    profile: &board_config::Profile,
) -> anyhow::Result<Score> {
    let Some(plan) = plan(seed, scenario) else {
        return Ok(Score {
            skipped: 1,
            ..Score::default()
        });
    };
    let (got, truths) = run(&plan, profile)?;
    anyhow::ensure!(
        got.len() == truths.len(),
        "{} frames decoded for {} rendered",
        got.len(),
        truths.len()
    );
    Ok(score(&plan, &got, &truths))
}
