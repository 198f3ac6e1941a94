//! The whole tracker behind one per-frame call: a grey frame in, tracked tags with poses out.
//!
//! [`Pipeline::process`] runs the detector, the geometry (undistortion, pose, table frame,
//! planar poses) and the tracks, and fills a [`FrameReport`] whose buffers were sized in
//! [`Pipeline::new`]: nothing is allocated per frame. The report also carries the frame's
//! raw detections with their untracked poses (`measure_detections`, with `alloc`, gives the
//! same for a single frame without a pipeline, as `traxbox detect` needs).
//!
//! The camera is fixed over the table, so the table frame, once found, is kept when the
//! board tags are covered and blended slowly toward each new estimate (that takes the board
//! tags' own noise out of every planar pose); a new estimate that stays far from the kept
//! one for a few frames (board or camera moved) replaces it and sets `table_changed`.

use crate::camera::CameraModel;
use crate::detector::{DetectError, Detection, Detector, DetectorStorage, FrameStats, LimitHits};
use crate::params::{Limits, Params};
use crate::pose::{estimate_pose_normalised, TagPose};
use crate::storage::{check_frame, BufferId, List, Sizes, StorageError};
use crate::table::{Planar, Roles, TableError, TableFrame, TableParams, TagGeometry};
use crate::track::{Observation, TrackParams, TrackState, Tracker, TrackerStorage, TRACK_NUMBERS};
use crate::view::GrayView;
#[cfg(feature = "alloc")]
use alloc::vec::Vec;

/// Blend weight of a new table estimate into the kept one (per frame): about 20 frames'
/// memory, which divides the board tags' noise by about 6.
const TABLE_BLEND: f32 = 0.05;
/// A table estimate whose board tags lie farther than this from the kept one's, across the
/// camera's line of sight ([`board_shift_mm`], mm at the table), is a move.
const TABLE_MOVED_MM: f32 = 5.0;
/// Consecutive far estimates before the kept table is replaced.
const TABLE_MOVED_FRAMES: u8 = 3;

/// One tracked tag in one frame's report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagReport {
    /// Track number, stable while the tag is tracked.
    pub track: u16,
    /// Tag ID.
    pub id: u16,
    /// Seen, occluded, lifted or in hand.
    pub state: TrackState,
    /// Corners in pixels (TL, TR, BR, BL), when seen in this frame.
    pub corners: Option<[[f32; 2]; 4]>,
    /// Last 3D pose (tag -> camera).
    pub pose: Option<TagPose>,
    /// Planar pose in board coordinates (steadied while resting), when a table frame exists.
    pub planar: Option<Planar>,
    /// 0..=1: reprojection error and bit errors of the last measurement, fading while occluded.
    pub quality: f32,
    /// Corners of the last measurement inferred from their sides, not measured (bit i:
    /// corner i, TL, TR, BR, BL); this frame's when seen.
    pub hidden_corners: u8,
    /// Share of the tag's outline the last measurement saw, percent 0..=100; this frame's
    /// when seen.
    pub outline_seen: u8,
}

/// One raw detection of this frame with its untracked geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionReport {
    /// The detector's output.
    pub detection: Detection,
    /// 3D pose (tag -> camera), `None` for a degenerate quad.
    pub pose: Option<TagPose>,
    /// Planar pose in board coordinates, when a table frame exists.
    pub planar: Option<Planar>,
    /// The tag is off the table (height or tilt beyond [`TableParams`]).
    pub lifted: bool,
}

/// Time spent per stage of the last frame, in the units of the clock given to
/// [`Pipeline::process_timed`] (all zero for [`Pipeline::process`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PipelineTimes {
    /// Detection (threshold, contours, decoding).
    pub detect: u64,
    /// Poses, table frame and planar poses.
    pub geometry: u64,
    /// Tracks.
    pub track: u64,
}

/// The limits hit in one frame: which capacity was too small, so what may be missing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameLimits {
    /// The detector's limits (tags per frame, contours, contour points).
    pub detector: LimitHits,
    /// Tag observations of this frame that no track took because every track slot
    /// (`TrackParams::max_tracks`) was in use.
    pub untracked: u16,
    /// Stages that stopped on their share of the frame budget ([`crate::budget`]).
    pub budget: crate::budget::Stopped,
}

impl FrameLimits {
    /// Whether any limit was hit.
    pub fn any(&self) -> bool {
        let d = self.detector;
        d.tags || d.contours || d.contour_points || self.untracked > 0 || self.budget.any()
    }
}

/// Everything the tracker knows after one frame; buffers are reused frame to frame.
#[derive(Debug)]
pub struct FrameReport<'a> {
    /// Timestamp given to [`Pipeline::process`], microseconds.
    pub timestamp_us: u64,
    /// The table frame in use (kept from earlier frames while the board is covered).
    pub table: Option<TableFrame>,
    /// The table frame was found or replaced in this frame: board coordinates changed.
    pub table_changed: bool,
    /// Why this frame gave no table estimate (e.g. a board tag covered); `None` when it did.
    pub table_error: Option<TableError>,
    /// A limit was hit: some tags may be missing from this frame (see `limits`).
    pub truncated: bool,
    /// Which limits were hit in this frame.
    pub limits: FrameLimits,
    /// The detector's statistics for this frame.
    pub detect_stats: FrameStats,
    /// Stage times.
    pub times: PipelineTimes,
    tags: List<'a, TagReport>,
    detections: List<'a, DetectionReport>,
}

impl FrameReport<'_> {
    /// Confirmed tracks: seen, occluded, lifted or in hand.
    pub fn tags(&self) -> &[TagReport] {
        &self.tags
    }

    /// This frame's raw detections with their untracked poses.
    pub fn detections(&self) -> &[DetectionReport] {
        &self.detections
    }
}

/// Every buffer a [`Pipeline`] works in; each needs [`Sizes::len`] of its [`BufferId`]
/// for [`Sizes::pipeline`] of the frame size, limits and track parameters.
#[derive(Debug)]
pub struct PipelineStorage<'a> {
    /// The detector's buffers.
    pub detector: DetectorStorage<'a>,
    /// The tracker's buffers.
    pub tracker: TrackerStorage<'a>,
    /// [`BufferId::Geometry`].
    pub geometry: List<'a, TagGeometry>,
    /// [`BufferId::Observations`].
    pub observations: List<'a, Observation>,
    /// [`BufferId::TagReports`].
    pub tags: List<'a, TagReport>,
    /// [`BufferId::DetectionReports`].
    pub detection_reports: List<'a, DetectionReport>,
}

impl Sizes {
    /// Sizes of a [`Pipeline`]'s storage: the detector's, the tracker's and the frame
    /// report's.
    pub const fn pipeline(
        width: usize,
        height: usize,
        limits: &Limits,
        track_params: &TrackParams,
    ) -> Sizes {
        let mut s = Sizes::detector(width, height, limits);
        s.max_tracks = TrackerStorage::tracks(track_params.max_tracks);
        s
    }
}

impl PipelineStorage<'_> {
    /// Items buffer `b` needs for `sizes`: the per-frame lists of geometry, observations and
    /// reports; 0 for the buffers of the stages the pipeline runs (each stage's storage says
    /// its own). A detector alone (`max_tracks` 0) has none.
    pub const fn len(sizes: &Sizes, b: BufferId) -> usize {
        let per_frame = if sizes.max_tracks > 0 {
            sizes.max_tags
        } else {
            0
        };
        match b {
            BufferId::Geometry | BufferId::Observations | BufferId::DetectionReports => per_frame,
            BufferId::TagReports => sizes.max_tracks,
            _ => 0,
        }
    }
}

#[cfg(feature = "alloc")]
impl PipelineStorage<'static> {
    /// Every buffer of `sizes` in its own allocation, made once.
    pub fn boxed(sizes: &Sizes) -> Result<Self, StorageError> {
        fn list<T>(sizes: &Sizes, b: BufferId) -> Result<List<'static, T>, StorageError> {
            List::with_capacity(b, PipelineStorage::len(sizes, b))
        }
        Ok(PipelineStorage {
            detector: DetectorStorage::boxed(sizes)?,
            tracker: TrackerStorage::boxed(sizes.max_tracks, sizes.max_tags)?,
            geometry: list(sizes, BufferId::Geometry)?,
            observations: list(sizes, BufferId::Observations)?,
            tags: list(sizes, BufferId::TagReports)?,
            detection_reports: list(sizes, BufferId::DetectionReports)?,
        })
    }
}

/// Detector, geometry and tracks working in storage checked at construction.
pub struct Pipeline<'a> {
    detector: Detector<'a>,
    camera: CameraModel,
    tag_mm: f32,
    roles: Roles,
    table_params: TableParams,
    tracker: Tracker<'a>,
    geometry: List<'a, TagGeometry>,
    observations: List<'a, Observation>,
    table: Option<TableFrame>,
    table_far: u8,
    report: FrameReport<'a>,
    /// Frames processed.
    frame: u32,
    /// Each track number's last seen corners, for [`follow_known`].
    follow: [Follow; TRACK_NUMBERS],
    /// Whether missed tracks are searched for ([`Pipeline::set_follow_known`]).
    follow_on: bool,
}

/// A track's last two sightings (image corners), kept to predict where it went.
#[derive(Debug, Clone, Copy)]
struct Follow {
    id: u16,
    /// Last frame the track was reported in (any state).
    reported: u32,
    seen_at: u32,
    corners: [[f32; 2]; 4],
    prev_at: u32,
    prev: [[f32; 2]; 4],
}

const NO_FOLLOW: Follow = Follow {
    id: u16::MAX,
    reported: u32::MAX,
    seen_at: 0,
    corners: [[0.0; 2]; 4],
    prev_at: 0,
    prev: [[0.0; 2]; 4],
};

/// Known tracks searched for per frame at most, whatever the budget's
/// [`crate::budget::Budget::known_searches`] (which bounds the search's cost when many
/// tracks are covered at once).
pub const MAX_FOLLOW: usize = 16;
/// Frames a missed track is searched for through a cover after it was last seen (1.5 s at
/// 30 fps): a card slid or resting under a hand is usually seen again sooner.
pub const FOLLOW_FRAMES: u16 = 45;
/// Frames of motion extrapolated at most from the last two sightings.
const FOLLOW_EXTRAPOLATE: u32 = 8;

impl Follow {
    /// Where the track's corners are predicted in frame `now`, and its speed (px per frame).
    fn predict(&self, now: u32) -> ([[f32; 2]; 4], f32) {
        let dt = self.seen_at.wrapping_sub(self.prev_at);
        let gap = now.wrapping_sub(self.seen_at).min(FOLLOW_EXTRAPOLATE) as f32;
        if dt == 0 || dt > 3 {
            return (self.corners, 0.0);
        }
        let mut out = self.corners;
        let mut speed = 0.0f32;
        for (o, (c, p)) in out
            .iter_mut()
            .zip(self.corners.iter().zip(self.prev.iter()))
        {
            let v = [(c[0] - p[0]) / dt as f32, (c[1] - p[1]) / dt as f32];
            speed += 0.25 * libm::hypotf(v[0], v[1]);
            *o = [c[0] + v[0] * gap, c[1] + v[1] * gap];
        }
        (out, speed)
    }
}

/// Searches this frame for the confirmed tracks that the detector did not find, at their
/// predicted places and then on the unread borders near them, through whatever covers them
/// (the most recently seen first, within the budget's
/// [`crate::budget::Budget::known_searches`] reads and [`MAX_FOLLOW`] tracks); the tags found
/// join the detector's list, and the number of the track each was found for goes in
/// `found_for`, in order. Returns how many were found.
fn follow_known(
    detector: &mut Detector,
    tracker: &Tracker,
    follow: &[Follow; TRACK_NUMBERS],
    frame: u32,
    view: &GrayView,
    found_for: &mut [u16; MAX_FOLLOW],
) -> usize {
    // (frames missed, track number, predicted corners, speed px per frame).
    let mut picks = [(0u16, 0usize, [[0.0f32; 2]; 4], 0.0f32); MAX_FOLLOW];
    let share = detector.limits().budget.known_searches;
    let cap = MAX_FOLLOW.min(usize::from(share));
    let mut n = 0;
    let mut left_out = false;
    for r in tracker.reports() {
        let Some(f) = follow.get(r.track as usize) else {
            continue;
        };
        if r.state == TrackState::Lifted
            || r.missed > FOLLOW_FRAMES
            || f.id != r.id
            || f.reported != frame.wrapping_sub(1)
        {
            continue;
        }
        let (pred, speed) = f.predict(frame);
        let pc = crate::quad::centre(&pred);
        let reach = crate::quad::mean_side(&pred) + 2.0 * speed;
        let found = detector.detections().iter().any(|d| {
            let c = crate::quad::centre(&d.corners);
            d.id == r.id && libm::hypotf(c[0] - pc[0], c[1] - pc[1]) < reach
        });
        if found {
            continue;
        }
        // Keep the most recently seen.
        let key = (r.missed, r.track as usize, pred, speed);
        if n < cap {
            picks[n] = key;
            n += 1;
            continue;
        }
        left_out = true;
        if let Some(worst) = picks[..n].iter_mut().max_by_key(|p| p.0) {
            if key.0 < worst.0 {
                *worst = key;
            }
        }
    }
    let mut found = 0;
    for &(_, track, pred, speed) in &picks[..n] {
        let f = &follow[track];
        if detector.stats().spent.known_searches >= share {
            left_out = true;
            break;
        }
        let mut hit = detector.find_known(view, &pred, f.id).is_some();
        if !hit && speed > 0.5 && detector.stats().spent.known_searches < share {
            hit = detector.find_known(view, &f.corners, f.id).is_some();
        }
        if !hit && detector.stats().spent.known_searches < share {
            // Slid on, out of its predicted place, since it was last seen.
            let side = crate::quad::mean_side(&f.corners);
            let gap = frame.wrapping_sub(f.seen_at).min(u32::from(FOLLOW_FRAMES)) as f32;
            let reach = (side + NEAR_SIDES_A_FRAME * side * gap).min(NEAR_MAX_SIDES * side);
            hit = detector
                .find_known_near(view, &pred, &f.corners, f.id, reach, share)
                .is_some();
        }
        if hit {
            // `follow` is indexed by track number, which is below TRACK_NUMBERS (256).
            found_for[found] = track as u16;
            found += 1;
        }
    }
    detector.note_known_stopped(left_out);
    found
}

/// How far a missed track's card may have slid since it was last seen, in its sides a
/// frame: 300 mm/s, the fastest push, moves a 35 mm card 0.29 of its side a frame at 30
/// fps.
const NEAR_SIDES_A_FRAME: f32 = 0.3;
/// Farthest a missed track's card is looked for from its predicted place, in its sides.
const NEAR_MAX_SIDES: f32 = 8.0;

/// What a [`Pipeline`] is built for: one value per profile section, fixed at start-up.
#[derive(Debug, Clone, Copy)]
pub struct PipelineConfig {
    /// Frame width in pixels.
    pub width: usize,
    /// Frame height in pixels.
    pub height: usize,
    /// Detection parameters (changeable later with [`Detector::set_params`]).
    pub params: Params,
    /// Capacities (tags, contours, contour points per frame).
    pub limits: Limits,
    /// The camera: intrinsics and lens distortion.
    pub camera: CameraModel,
    /// The printed tags' outer side in millimetres.
    pub tag_mm: f32,
    /// Which IDs are the board's and the start's.
    pub roles: Roles,
    /// Tracking parameters.
    pub track: TrackParams,
}

impl PipelineConfig {
    /// The sizes of this pipeline's storage ([`Sizes::pipeline`]).
    pub const fn sizes(&self) -> Sizes {
        Sizes::pipeline(self.width, self.height, &self.limits, &self.track)
    }
}

#[cfg(feature = "alloc")]
impl Pipeline<'static> {
    /// [`Pipeline::new`] with its storage allocated once, here ([`PipelineConfig::sizes`]
    /// tells how much).
    pub fn boxed(config: &PipelineConfig) -> Result<Self, StorageError> {
        check_frame(config.width, config.height)?;
        let storage = PipelineStorage::boxed(&config.sizes())?;
        Pipeline::new(config, storage)
    }
}

impl<'a> Pipeline<'a> {
    /// A pipeline for `config` working in `storage`; checks the frame size and every buffer
    /// against [`PipelineConfig::sizes`].
    pub fn new(
        config: &PipelineConfig,
        storage: PipelineStorage<'a>,
    ) -> Result<Self, StorageError> {
        let PipelineConfig {
            width,
            height,
            params,
            limits,
            camera,
            tag_mm,
            roles,
            track: track_params,
        } = *config;
        check_frame(width, height)?;
        let sizes = config.sizes();
        let n = limits.max_tags;
        let s = storage;
        let mut detector = Detector::new(width, height, params, limits, s.detector)?;
        detector.set_lens(Some(camera));
        Ok(Pipeline {
            detector,
            camera,
            tag_mm,
            roles,
            table_params: TableParams::default(),
            tracker: Tracker::new(track_params, n, s.tracker)?,
            geometry: s.geometry.fit(
                BufferId::Geometry,
                PipelineStorage::len(&sizes, BufferId::Geometry),
            )?,
            observations: s.observations.fit(
                BufferId::Observations,
                PipelineStorage::len(&sizes, BufferId::Observations),
            )?,
            table: None,
            table_far: 0,
            frame: 0,
            follow: [NO_FOLLOW; TRACK_NUMBERS],
            follow_on: true,
            report: FrameReport {
                timestamp_us: 0,
                table: None,
                table_changed: false,
                table_error: None,
                truncated: false,
                limits: FrameLimits::default(),
                detect_stats: FrameStats::default(),
                times: PipelineTimes::default(),
                tags: s.tags.fit(
                    BufferId::TagReports,
                    PipelineStorage::len(&sizes, BufferId::TagReports),
                )?,
                detections: s.detection_reports.fit(
                    BufferId::DetectionReports,
                    PipelineStorage::len(&sizes, BufferId::DetectionReports),
                )?,
            },
        })
    }

    /// Turns the search for missed tracks near their predicted places on or off (on by
    /// default; it once lost a covered twin-ID tag in tests/tests/cover_sequence.rs, whose
    /// partial read under the arriving hand looked lifted, which the tracker no longer takes
    /// from a read with inferred corners).
    pub fn set_follow_known(&mut self, on: bool) {
        self.follow_on = on;
    }

    /// The detector (parameters, statistics, debug images).
    pub fn detector(&mut self) -> &mut Detector<'a> {
        &mut self.detector
    }

    /// The camera model in use.
    pub fn camera(&self) -> &CameraModel {
        &self.camera
    }

    /// Replaces the plane-fit and lifted thresholds; takes effect from the next frame.
    pub fn set_table_params(&mut self, params: TableParams) {
        self.table_params = params;
    }

    /// The tracker (its cumulative counters: observations dropped, tracks removed).
    pub fn tracker(&self) -> &Tracker<'a> {
        &self.tracker
    }

    /// Forgets the table frame and all tracks (e.g. after the camera was moved).
    pub fn reset(&mut self) {
        self.follow = [NO_FOLLOW; TRACK_NUMBERS];
        self.table = None;
        self.table_far = 0;
        self.tracker.clear();
    }

    /// The report of the last frame.
    pub fn report(&self) -> &FrameReport<'a> {
        &self.report
    }

    /// Processes one frame taken at `timestamp_us`; allocates nothing.
    pub fn process(
        &mut self,
        view: &GrayView,
        timestamp_us: u64,
    ) -> Result<&FrameReport<'a>, DetectError> {
        self.process_timed(view, timestamp_us, &mut || 0)
    }

    /// As [`Pipeline::process`], timing each stage with `clock` (any monotonic counter).
    pub fn process_timed(
        &mut self,
        view: &GrayView,
        timestamp_us: u64,
        clock: &mut dyn FnMut() -> u64,
    ) -> Result<&FrameReport<'a>, DetectError> {
        let t0 = clock();
        self.detector.detect_timed(view, clock)?;
        self.frame = self.frame.wrapping_add(1);
        let full = self.detector.detections().len();
        // Tracks the detector missed are looked for where they were going.
        let mut found_for = [0u16; MAX_FOLLOW];
        let found_known = if self.follow_on {
            follow_known(
                &mut self.detector,
                &self.tracker,
                &self.follow,
                self.frame,
                view,
                &mut found_for,
            )
        } else {
            0
        };
        let detections = self.detector.detections();
        let t1 = clock();
        let r = &mut self.report;
        r.timestamp_us = timestamp_us;
        r.table_changed = false;
        // The planar poses against this frame's estimate are not needed: they are taken
        // against the kept table below, which exists whenever the estimate does.
        let estimate = measure_poses(
            &self.camera,
            self.tag_mm,
            &self.roles,
            &self.table_params,
            self.table.as_ref(),
            detections,
            &mut self.geometry,
            &mut r.detections,
        );
        let stats = *self.detector.stats();
        r.detect_stats = stats;
        r.truncated = stats.truncated;
        // Keep, blend or replace the table frame.
        match estimate {
            Ok(new) => {
                r.table_error = None;
                match self.table {
                    None => {
                        self.table = Some(new);
                        r.table_changed = true;
                    }
                    Some(old) => {
                        if board_shift_mm(&old, &new) > TABLE_MOVED_MM {
                            self.table_far += 1;
                            if self.table_far >= TABLE_MOVED_FRAMES {
                                self.table = Some(new);
                                self.table_far = 0;
                                r.table_changed = true;
                            }
                        } else {
                            self.table_far = 0;
                            self.table = Some(old.blended(&new, TABLE_BLEND));
                        }
                    }
                }
            }
            Err(e) => r.table_error = Some(e),
        }
        r.table = self.table;
        // Planar poses against the kept (smoothed) table, not this frame's estimate.
        if let Some(table) = &self.table {
            set_planar(
                table,
                &self.camera,
                &self.table_params,
                self.tag_mm,
                &mut r.detections,
            );
        }
        let t2 = clock();
        self.observations.clear();
        for (i, d) in r.detections.iter().enumerate() {
            // Both lists hold `max_tags`: every detection has room.
            let _ = self.observations.push(Observation {
                known_for: i
                    .checked_sub(full)
                    .filter(|&k| k < found_known)
                    .map(|k| found_for[k]),
                id: d.detection.id,
                corners: d.detection.corners,
                pose: d.pose,
                planar: d.planar,
                lifted: d.lifted,
                quality: quality(d),
                hidden_corners: d.detection.hidden_corners,
                outline_seen: d.detection.outline_seen,
            });
        }
        if r.table_changed {
            self.tracker.restart_filters();
        }
        // The frame goes along: resting tracks learn the table around them from it, and a
        // missed tag's place is judged in it (covered or removed).
        let tracks = self
            .tracker
            .update_at(&self.observations, Some(view), timestamp_us);
        for t in tracks.iter() {
            let Some(f) = self.follow.get_mut(t.track as usize) else {
                continue;
            };
            if f.id != t.id || f.reported != self.frame.wrapping_sub(1) {
                *f = Follow {
                    id: t.id,
                    reported: self.frame,
                    seen_at: self.frame,
                    corners: t.corners,
                    prev_at: self.frame,
                    prev: t.corners,
                };
                continue;
            }
            f.reported = self.frame;
            if t.missed == 0 {
                f.prev = f.corners;
                f.prev_at = f.seen_at;
                f.corners = t.corners;
                f.seen_at = self.frame;
            }
        }
        r.tags.clear();
        for t in tracks.iter().take(r.tags.capacity()) {
            // `take` above keeps within the list's capacity.
            let _ = r.tags.push(TagReport {
                track: t.track,
                id: t.id,
                state: t.state,
                corners: matches!(t.state, TrackState::Seen | TrackState::Lifted)
                    .then_some(t.corners),
                pose: t.pose,
                planar: t.planar,
                quality: t.quality,
                hidden_corners: t.hidden_corners,
                outline_seen: t.outline_seen,
            });
        }
        r.limits = FrameLimits {
            detector: stats.limits,
            untracked: self.tracker.dropped_last(),
            budget: self.detector.stats().spent.stopped,
        };
        r.truncated = stats.truncated || r.limits.any();
        let t3 = clock();
        r.times = PipelineTimes {
            detect: t1.wrapping_sub(t0),
            geometry: t2.wrapping_sub(t1),
            track: t3.wrapping_sub(t2),
        };
        Ok(&self.report)
    }
}

/// How far the board tags' centres of table estimate `new` lie from those of `old` across
/// the camera's line of sight: the largest of the three, in mm at the table (their image
/// displacement times their distance). The board tags' depth and the plane's tilt are
/// single-view estimates, noisy by tens of mm and degrees for small tags seen head-on from
/// far, while the tags themselves sit still in the image: a moved camera or board moves
/// them there, the noise does not. Judged by depth and tilt as well, every estimate looked
/// like a move, and the kept table was replaced by a single frame's every third frame.
fn board_shift_mm(old: &TableFrame, new: &TableFrame) -> f32 {
    let mut worst = 0.0f32;
    for k in 0..3 {
        let centre = |t: &TableFrame| {
            let [x, y] = t.corners_mm[k];
            t.board_to_camera([x, y, 0.0])
        };
        let (a, b) = (centre(old), centre(new));
        if a[2] <= 0.0 || b[2] <= 0.0 {
            return f32::INFINITY;
        }
        let across = libm::hypotf(a[0] / a[2] - b[0] / b[2], a[1] / a[2] - b[1] / b[2]) * a[2];
        worst = worst.max(across);
    }
    worst
}

/// Quality 0..=1 of one measurement: 1 for a clean read with a reprojection error well
/// under a pixel, halved at 0.5 px, lower for a corrected bit or a failed pose.
fn quality(d: &DetectionReport) -> f32 {
    let Some(pose) = d.pose else {
        return 0.1;
    };
    let e = pose.reproj_err_px / 0.5;
    let q = 1.0 / (1.0 + e * e);
    if d.detection.bit_errors > 0 {
        q * 0.7
    } else {
        q
    }
}

/// Geometry of one frame's detections without tracking: poses for all, the table frame
/// estimated from them (`prior` resolves duplicated board IDs) and, when it exists,
/// planar poses against it. Fills caller-owned buffers (cleared first, filled up to their
/// capacity), so it allocates nothing when they were sized beforehand.
#[allow(clippy::too_many_arguments)] // the pipeline's pieces, passed apart to keep it usable alone
pub fn measure_into(
    camera: &CameraModel,
    tag_mm: f32,
    roles: &Roles,
    table_params: &TableParams,
    prior: Option<&TableFrame>,
    detections: &[Detection],
    geometry: &mut List<'_, TagGeometry>,
    out: &mut List<'_, DetectionReport>,
) -> Result<TableFrame, TableError> {
    let table = measure_poses(
        camera,
        tag_mm,
        roles,
        table_params,
        prior,
        detections,
        geometry,
        out,
    )?;
    set_planar(&table, camera, table_params, tag_mm, out);
    Ok(table)
}

/// Fills each report's planar pose and lifted flag against `table`.
fn set_planar(
    table: &TableFrame,
    camera: &CameraModel,
    table_params: &TableParams,
    tag_mm: f32,
    reports: &mut [DetectionReport],
) {
    for d in reports.iter_mut() {
        let norm = d.detection.corners.map(|p| camera.undistort(p));
        d.planar = table.planar(&norm, tag_mm).map(|p| p.0);
        d.lifted = d
            .pose
            .is_some_and(|p| table.is_lifted(&p, table_params, camera.fx, tag_mm));
    }
}

/// [`measure_into`] without the planar poses: poses for all and the table frame.
#[allow(clippy::too_many_arguments)] // as measure_into
fn measure_poses(
    camera: &CameraModel,
    tag_mm: f32,
    roles: &Roles,
    table_params: &TableParams,
    prior: Option<&TableFrame>,
    detections: &[Detection],
    geometry: &mut List<'_, TagGeometry>,
    out: &mut List<'_, DetectionReport>,
) -> Result<TableFrame, TableError> {
    geometry.clear();
    out.clear();
    for d in detections.iter().take(out.capacity()) {
        let norm = d.corners.map(|p| camera.undistort(p));
        let pose = estimate_pose_normalised(camera, &d.corners, &norm, tag_mm);
        if let Some(pose) = pose {
            if geometry.len() < geometry.capacity() {
                let _ = geometry.push(TagGeometry {
                    id: d.id,
                    pose,
                    norm,
                    depth_slack_mm: table_params.depth_slack_mm(&pose, camera.fx, tag_mm),
                    side_mm: if d.hidden_corners == 0 { tag_mm } else { 0.0 },
                });
            }
        }
        // `take` above keeps within the list's capacity.
        let _ = out.push(DetectionReport {
            detection: *d,
            pose,
            planar: None,
            lifted: false,
        });
    }
    TableFrame::from_tags(geometry, roles, table_params, prior)
}

/// [`measure_into`] for one-off use (e.g. `traxbox detect` on a single image): allocates
/// its result, so not for the per-frame path.
#[cfg(feature = "alloc")]
pub fn measure_detections(
    camera: &CameraModel,
    tag_mm: f32,
    roles: &Roles,
    detections: &[Detection],
) -> (Vec<DetectionReport>, Result<TableFrame, TableError>) {
    let mut geometry = List::from_vec(Vec::with_capacity(detections.len()));
    let mut out = List::from_vec(Vec::with_capacity(detections.len()));
    let table = measure_into(
        camera,
        tag_mm,
        roles,
        &TableParams::default(),
        None,
        detections,
        &mut geometry,
        &mut out,
    );
    (out.to_vec(), table)
}
