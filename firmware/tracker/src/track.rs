//! Tracks across frames: per-frame tag observations in, confirmed, occluded and steadied tags out.
//!
//! - A new tag is reported once it was seen in `confirm_frames` consecutive frames at a
//!   consistent place, so a tag moving fast is not mistaken for two.
//! - A tag that vanishes stays reported as occluded, with its last pose, while its place
//!   does not show bare table (a hand over a track must not break the railway), and goes
//!   once it does. A resting tag's track learns how the table around it looks
//!   ([`crate::cover::Surround`]); when the tag is missed, its place is judged in the
//!   frame: bare table for `removed_frames` frames in a row drops the track, anything else
//!   (a hand, an arm, a cup, the tag unreadable) keeps it, up to `occluded_max_frames`.
//!   A track that could not learn its surround keeps a plain time limit: [`HANDLED_FRAMES`]
//!   when the tag vanished while sliding on the table (the hand that slid it rests on it),
//!   `occluded_frames` otherwise (it was carried or held up, or no frame was given). A
//!   track keeps its number through a cover, and a tag moved a little under the cover
//!   comes back as the same track (the gate of a missed track is twice as wide).
//! - Only 13 codes exist but a game set has 16 tags: one ID may be at several places.
//!   Each place is its own track, matched by proximity, with its own track number.
//! - Track numbers are below [`TRACK_NUMBERS`] (256, so they fit the wire's one-byte field)
//!   and unique among live tracks: a new track takes the next number, round-robin, that no
//!   live track holds, so a freed number comes back as late as possible.
//! - A resting tag (its corners moved, summed over the four, less than `move_px` from the
//!   resting estimate) has its planar pose averaged over a window, which brings sensor
//!   noise down by the window's square root. A tag that moves is followed at once (the
//!   window restarts). A frame in which only one or two corners jump (a misfitted corner)
//!   is held back for one frame and accepted only if the next frame agrees, so a single
//!   bad frame does not reach the output and a bad first pose cannot freeze: every move
//!   restarts the window from the new measurement.
//!
//! Storage is checked once in [`Tracker::new`]; [`Tracker::update`] allocates nothing.

use crate::cover::{Look, Surround};
use crate::params::{check, ParamError};
use crate::pose::TagPose;
use crate::storage::{BufferId, List, Sizes, StorageError};
use crate::table::{wrap_deg, Planar};
use crate::view::GrayView;
use core::ops::RangeInclusive;

/// Largest averaging window, in frames (the per-track ring buffer's size).
pub const MAX_WINDOW: usize = 64;
/// Track numbers in use: 0..TRACK_NUMBERS, so a number fits the wire's one-byte `track`
/// field, and [`MAX_TRACKS`] tracks can always be numbered apart.
pub const TRACK_NUMBERS: usize = 256;

/// Allowed `max_tracks`: every live track needs a number of its own.
pub const MAX_TRACKS: RangeInclusive<usize> = 1..=TRACK_NUMBERS;
/// Allowed `confirm_frames` (1 reports a tag in the frame it first appears).
pub const CONFIRM_FRAMES: RangeInclusive<u8> = 1..=u8::MAX;
/// Allowed `occluded_frames` (every value).
pub const OCCLUDED_FRAMES: RangeInclusive<u16> = 0..=u16::MAX;
/// Allowed `occluded_max_frames` (every value).
pub const OCCLUDED_MAX_FRAMES: RangeInclusive<u16> = 0..=u16::MAX;
/// Allowed `removed_frames` (1 drops a track on the first bare-table frame).
pub const REMOVED_FRAMES: RangeInclusive<u8> = 1..=15;
/// Allowed `gate_px` in pixels.
pub const GATE_PX: RangeInclusive<f32> = 1.0..=1000.0;
/// Allowed `gate_sides` in tag sides (0 leaves `gate_px` alone).
pub const GATE_SIDES: RangeInclusive<f32> = 0.0..=10.0;
/// Allowed `move_px` in pixels, summed over the four corners.
pub const MOVE_PX: RangeInclusive<f32> = 0.0..=100.0;
/// Allowed `window` in frames.
pub const WINDOW: RangeInclusive<usize> = 1..=MAX_WINDOW;
/// Frames a seen tag must have stayed still (corners within `move_px`) before its track
/// learns the table around it: a tag still being put down is not learnt with the hand.
pub const SETTLE_FRAMES: u16 = 4;

/// Frames a tag that vanished while a hand slid it on the table (before it lay still at its
/// new place for [`SETTLE_FRAMES`], so with no surround learnt there) stays reported as
/// occluded: the hand most likely rests on it. 10 s at 30 fps, the longest rest the thesis's
/// players asked for; `occluded_max_frames` caps it.
pub const HANDLED_FRAMES: u16 = 300;

/// Tracking parameters; see each field for unit, typical value and effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackParams {
    /// Tracks held at once, confirmed or not ([`MAX_TRACKS`]: 1..=256, default 64: two game
    /// sets plus spurious tags).
    pub max_tracks: usize,
    /// Consecutive frames a new tag must be seen before it is reported ([`CONFIRM_FRAMES`],
    /// default 2).
    pub confirm_frames: u8,
    /// Frames a vanished tag whose place cannot be judged (no surround learnt, no frame
    /// given, or the place leaves the image) stays reported as occluded before it is dropped
    /// (default 30, one second at 30 fps; the thesis used 5); a tag that vanished while
    /// sliding on the table is held for [`HANDLED_FRAMES`] instead.
    pub occluded_frames: u16,
    /// Frames a vanished tag whose place shows a cover stays reported as occluded
    /// (default 1800, one minute at 30 fps; at least 300 keeps the 10 s a hand may rest).
    /// A cover that stays longer is taken as a tag gone under something for good.
    pub occluded_max_frames: u16,
    /// Consecutive frames in which a vanished tag's place must show bare table before the
    /// track is dropped ([`REMOVED_FRAMES`], default 3: one frame's noise cannot drop a
    /// covered tag, and a removed tag is gone in a tenth of a second).
    pub removed_frames: u8,
    /// Smallest distance in pixels between a detection's centre and a track's last centre
    /// that still counts as the same tag ([`GATE_PX`], default 40).
    pub gate_px: f32,
    /// Same gate in tag sides, for large tags near the camera ([`GATE_SIDES`], default 1.0);
    /// the larger of the two gates applies; an occluded track's gate is twice as wide.
    pub gate_sides: f32,
    /// Sum of the four corners' displacements, in pixels, above which a tag has moved
    /// ([`MOVE_PX`], default 4; the thesis used 10 px over 3 corners). Corner noise of 0.2 px
    /// sums to about 1 px; lower values follow small nudges sooner, higher ones smooth more.
    pub move_px: f32,
    /// Frames averaged for a resting tag ([`WINDOW`]: 1..=[`MAX_WINDOW`], default 64, about
    /// 2 s). At sensor noise the output's standard deviation falls by the square root of this.
    pub window: usize,
}

impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            max_tracks: 64,
            confirm_frames: 2,
            occluded_frames: 30,
            occluded_max_frames: 1800,
            removed_frames: 3,
            gate_px: 40.0,
            gate_sides: 1.0,
            move_px: 4.0,
            window: 64,
        }
    }
}

/// Parameters [`Tracker::new`] clamps into their ranges (the others are used as given).
const CLAMPED_FIELDS: usize = 4;

impl TrackParams {
    /// Checks every field against its range; the first field out of range is the error
    /// (fields in declaration order).
    pub fn validate(&self) -> Result<(), ParamError> {
        check("max_tracks", self.max_tracks, &MAX_TRACKS)?;
        check("confirm_frames", self.confirm_frames, &CONFIRM_FRAMES)?;
        check("occluded_frames", self.occluded_frames, &OCCLUDED_FRAMES)?;
        check(
            "occluded_max_frames",
            self.occluded_max_frames,
            &OCCLUDED_MAX_FRAMES,
        )?;
        check("removed_frames", self.removed_frames, &REMOVED_FRAMES)?;
        check("gate_px", self.gate_px, &GATE_PX)?;
        check("gate_sides", self.gate_sides, &GATE_SIDES)?;
        check("move_px", self.move_px, &MOVE_PX)?;
        check("window", self.window, &WINDOW)
    }
}

/// One tag seen in one frame, as the tracker takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Tag ID.
    pub id: u16,
    /// Image corners in pixels (TL, TR, BR, BL).
    pub corners: [[f32; 2]; 4],
    /// Its 3D pose, when one could be computed.
    pub pose: Option<TagPose>,
    /// Its planar pose, when a table frame exists.
    pub planar: Option<Planar>,
    /// The tag is off the table (see [`crate::table::TableFrame::is_lifted`]).
    pub lifted: bool,
    /// Measurement quality 0..=1 (1 = clean detection, small reprojection error).
    pub quality: f32,
    /// Found only as a known track's tag, near its predicted place
    /// ([`crate::detector::Detector::find_known`]): it updates that track but never starts one.
    pub known_only: bool,
}

/// What a reported track is doing in this frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackState {
    /// Seen in this frame, on the table.
    Seen,
    /// Not seen in this frame; pose and corners are the last known ones.
    Occluded,
    /// Seen in this frame, but held above or tilted off the table.
    Lifted,
}

/// One confirmed track's state after a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackReport {
    /// Track number below [`TRACK_NUMBERS`]: stays the same while the tag is tracked,
    /// unique among live tracks.
    pub track: u16,
    /// Tag ID.
    pub id: u16,
    /// Seen, occluded or lifted.
    pub state: TrackState,
    /// Last seen corners in pixels (TL, TR, BR, BL).
    pub corners: [[f32; 2]; 4],
    /// Last 3D pose (unfiltered).
    pub pose: Option<TagPose>,
    /// Planar pose, averaged while the tag rests.
    pub planar: Option<Planar>,
    /// 0..=1: the measurement's quality, fading while occluded.
    pub quality: f32,
    /// The tag is resting (its planar pose is being averaged).
    pub resting: bool,
    /// Frames since the tag was last seen (0 when seen).
    pub missed: u16,
}

/// One track's state (opaque: named only to give [`TrackerStorage::tracks`] its memory).
#[derive(Debug, Clone, Copy)]
pub struct Track {
    number: u16,
    id: u16,
    hits: u8,
    confirmed: bool,
    missed: u16,
    matched: bool,
    last: Observation,
    /// Mean corners of the frames in the window: the resting estimate.
    anchor: [[f32; 2]; 4],
    /// Planar window: x, y and theta relative to `theta_ref`.
    window: [[f32; 3]; MAX_WINDOW],
    len: usize,
    head: usize,
    theta_ref: f32,
    /// Frames averaged into `anchor` (capped at the window length).
    anchor_n: usize,
    /// The previous frame was held back as a suspected corner error.
    suspect: Option<[[f32; 2]; 4]>,
    output: Option<Planar>,
    /// Consecutive seen frames with the corners still (within `move_px` of the previous).
    still: u16,
    /// How the table around the resting tag looks.
    surround: Surround,
    /// Consecutive missed frames whose place showed bare table.
    bare_run: u8,
    /// Consecutive missed frames whose place could not be judged.
    unknown_run: u16,
    /// Missed, with another tag resting on its place this frame: it was taken away.
    replaced: bool,
    /// The lifted flags of the last eight observations, the newest in bit 0.
    lifted_bits: u8,
}

impl Track {
    fn new(number: u16, obs: &Observation) -> Track {
        let mut t = Track {
            number,
            id: obs.id,
            hits: 1,
            confirmed: false,
            missed: 0,
            matched: true,
            last: *obs,
            anchor: obs.corners,
            window: [[0.0; 3]; MAX_WINDOW],
            len: 0,
            head: 0,
            theta_ref: 0.0,
            anchor_n: 1,
            suspect: None,
            output: None,
            still: 0,
            surround: Surround::new(),
            bare_run: 0,
            unknown_run: 0,
            replaced: false,
            lifted_bits: u8::from(obs.lifted),
        };
        t.restart(obs);
        t
    }

    /// Missed frames whose place cannot be judged that the track is held for: a tag that
    /// vanished while sliding on the table (never still where it went, not held up, no
    /// surround learnt there) went under the hand that moved it, and is held like a covered
    /// one for [`HANDLED_FRAMES`]; any other for `occluded_frames`.
    fn unjudged_hold(&self, params: &TrackParams) -> u16 {
        if !self.surround.is_valid() && self.still < SETTLE_FRAMES && !self.held_up() {
            HANDLED_FRAMES.min(params.occluded_max_frames)
        } else {
            params.occluded_frames
        }
    }

    /// Held up in the air when it was last seen: lifted in its last frame, or read flat
    /// and then lifted again within its last eight. A card held up reads flat now and then
    /// (its height is measured from one view), so flat last frames do not put it on the
    /// table; a tag set down goes from lifted to flat once and stays flat.
    fn held_up(&self) -> bool {
        // Bit i (newest in bit 0) lifted while bit i + 1, one frame older, was flat; only
        // bits of frames actually observed, the oldest of them having no older one.
        let known = u32::from(self.hits.min(8));
        let mask = ((1u32 << known) - 1) >> 1;
        let b = u32::from(self.lifted_bits);
        let relifted = b & !(b >> 1) & mask;
        self.last.lifted || relifted != 0
    }

    /// Starts a new resting window from `obs` (a move, a new track, a re-acquired tag).
    fn restart(&mut self, obs: &Observation) {
        self.anchor = obs.corners;
        self.anchor_n = 1;
        self.len = 0;
        self.head = 0;
        self.suspect = None;
        self.output = obs.planar;
        if let Some(p) = obs.planar {
            self.theta_ref = p.theta_deg;
            self.push(p);
        }
    }

    fn push(&mut self, p: Planar) {
        let rel = wrap_deg(p.theta_deg - self.theta_ref);
        self.window[self.head] = [p.x_mm, p.y_mm, rel];
        self.head = (self.head + 1) % MAX_WINDOW;
        self.len = (self.len + 1).min(MAX_WINDOW);
    }

    fn mean(&self, window: usize) -> Option<Planar> {
        let n = self.len.min(window);
        if n == 0 {
            return None;
        }
        let mut s = [0.0f32; 3];
        for k in 0..n {
            let e = &self.window[(self.head + MAX_WINDOW - 1 - k) % MAX_WINDOW];
            for d in 0..3 {
                s[d] += e[d];
            }
        }
        let inv = 1.0 / n as f32;
        Some(Planar {
            x_mm: s[0] * inv,
            y_mm: s[1] * inv,
            theta_deg: wrap_deg(self.theta_ref + s[2] * inv),
        })
    }

    /// Feeds one matched observation through the rest/move filter.
    fn observe(&mut self, obs: &Observation, params: &TrackParams) {
        let mut total = 0.0;
        let mut moved = 0;
        for i in 0..4 {
            let d = libm::hypotf(
                obs.corners[i][0] - self.anchor[i][0],
                obs.corners[i][1] - self.anchor[i][1],
            );
            total += d;
            if d > params.move_px * 0.25 {
                moved += 1;
            }
        }
        let planar_appeared = obs.planar.is_some() && self.len == 0;
        if planar_appeared || obs.planar.is_none() {
            self.restart(obs);
        } else if total <= params.move_px {
            self.suspect = None;
            self.anchor_n = (self.anchor_n + 1).min(params.window);
            let w = 1.0 / self.anchor_n as f32;
            for i in 0..4 {
                for k in 0..2 {
                    self.anchor[i][k] += (obs.corners[i][k] - self.anchor[i][k]) * w;
                }
            }
            if let Some(p) = obs.planar {
                self.push(p);
            }
            self.output = self.mean(params.window);
        } else if moved >= 3 || self.len < 3 || self.missed > 0 {
            // All corners went the same way: a real move, follow at once. So does a tag
            // whose resting estimate has no support yet (never freeze a bad first pose).
            self.restart(obs);
        } else {
            // One or two corners jumped: hold the resting estimate for a frame unless the
            // previous frame already disagreed in the same way (then it is real).
            let agrees = self.suspect.is_some_and(|s| {
                let d: f32 = obs
                    .corners
                    .iter()
                    .zip(s.iter())
                    .map(|(a, b)| libm::hypotf(a[0] - b[0], a[1] - b[1]))
                    .sum();
                d <= params.move_px
            });
            if agrees {
                self.restart(obs);
            } else {
                self.suspect = Some(obs.corners);
                // Keep the last good corners and pose for the report.
                return;
            }
        }
        self.last = *obs;
    }
}

/// A [`Tracker`]'s memory: `tracks` and `reports` hold `max_tracks` (clamped into [`MAX_TRACKS`]),
/// `assignment` the observations per frame.
#[derive(Debug)]
pub struct TrackerStorage<'a> {
    /// [`BufferId::Tracks`].
    pub tracks: List<'a, Track>,
    /// [`BufferId::TrackReports`].
    pub reports: List<'a, TrackReport>,
    /// [`BufferId::Assignment`].
    pub assignment: List<'a, Option<usize>>,
}

impl TrackerStorage<'_> {
    /// The tracks a [`Tracker`] holds for `max_tracks`: clamped into [`MAX_TRACKS`], as the
    /// tracker does.
    pub const fn tracks(max_tracks: usize) -> usize {
        let (lo, hi) = (*MAX_TRACKS.start(), *MAX_TRACKS.end());
        if max_tracks < lo {
            lo
        } else if max_tracks > hi {
            hi
        } else {
            max_tracks
        }
    }

    /// Items buffer `b` needs for `sizes` (`max_tracks` already clamped, `max_tags`
    /// observations a frame); 0 for the buffers of other stages, and for a detector alone
    /// (`max_tracks` 0).
    pub const fn len(sizes: &Sizes, b: BufferId) -> usize {
        match b {
            BufferId::Tracks | BufferId::TrackReports => sizes.max_tracks,
            BufferId::Assignment if sizes.max_tracks > 0 => sizes.max_tags,
            _ => 0,
        }
    }
}

#[cfg(feature = "alloc")]
impl TrackerStorage<'static> {
    /// Room for `max_tracks` tracks (clamped into [`MAX_TRACKS`]) and `max_observations`
    /// observations per frame, each list in its own allocation, made once.
    pub fn boxed(max_tracks: usize, max_observations: usize) -> Result<Self, StorageError> {
        let n = clamp(max_tracks, &MAX_TRACKS);
        Ok(TrackerStorage {
            tracks: List::with_capacity(BufferId::Tracks, n)?,
            reports: List::with_capacity(BufferId::TrackReports, n)?,
            assignment: List::with_capacity(BufferId::Assignment, max_observations)?,
        })
    }
}

/// Confirms, follows and steadies tags across frames; all storage checked in [`Tracker::new`].
pub struct Tracker<'a> {
    params: TrackParams,
    tracks: List<'a, Track>,
    reports: List<'a, TrackReport>,
    /// For each observation of the frame: the track it updated, if any.
    assignment: List<'a, Option<usize>>,
    next_number: u16,
    /// What [`Tracker::new`] clamped: the first `clamped_len` entries.
    clamped: [ParamError; CLAMPED_FIELDS],
    clamped_len: usize,
    dropped: u32,
    dropped_last: u16,
    removed: u32,
}

#[cfg(feature = "alloc")]
impl Tracker<'static> {
    /// [`Tracker::new`] with its storage allocated once, here.
    pub fn boxed(params: TrackParams, max_observations: usize) -> Result<Self, StorageError> {
        let storage = TrackerStorage::boxed(params.max_tracks, max_observations)?;
        Tracker::new(params, max_observations, storage)
    }
}

impl<'a> Tracker<'a> {
    /// A tracker for up to `max_observations` observations per frame in `storage`; checks
    /// that it holds `max_tracks` tracks and reports and `max_observations` assignments.
    /// `window`, `max_tracks`, `confirm_frames` and `removed_frames` outside their ranges
    /// are clamped into them, and each such value is listed by [`Tracker::clamped`]; call
    /// [`TrackParams::validate`] first to refuse them instead.
    pub fn new(
        params: TrackParams,
        max_observations: usize,
        storage: TrackerStorage<'a>,
    ) -> Result<Self, StorageError> {
        let unused = ParamError {
            field: "",
            value: crate::params::Num::Int(0),
            min: crate::params::Num::Int(0),
            max: crate::params::Num::Int(0),
        };
        let mut clamped = [unused; CLAMPED_FIELDS];
        let mut clamped_len = 0;
        let mut note = |e: Result<(), ParamError>| {
            if let (Err(e), Some(slot)) = (e, clamped.get_mut(clamped_len)) {
                *slot = e;
                clamped_len += 1;
            }
        };
        note(check("max_tracks", params.max_tracks, &MAX_TRACKS));
        note(check(
            "confirm_frames",
            params.confirm_frames,
            &CONFIRM_FRAMES,
        ));
        note(check(
            "removed_frames",
            params.removed_frames,
            &REMOVED_FRAMES,
        ));
        note(check("window", params.window, &WINDOW));
        let params = TrackParams {
            max_tracks: clamp(params.max_tracks, &MAX_TRACKS),
            confirm_frames: clamp(params.confirm_frames, &CONFIRM_FRAMES),
            removed_frames: clamp(params.removed_frames, &REMOVED_FRAMES),
            window: clamp(params.window, &WINDOW),
            ..params
        };
        Ok(Tracker {
            tracks: storage.tracks.fit(BufferId::Tracks, params.max_tracks)?,
            reports: storage
                .reports
                .fit(BufferId::TrackReports, params.max_tracks)?,
            assignment: storage
                .assignment
                .fit(BufferId::Assignment, max_observations)?,
            params,
            next_number: 0,
            clamped,
            clamped_len,
            dropped: 0,
            dropped_last: 0,
            removed: 0,
        })
    }

    /// Parameters in use (after the clamping [`Tracker::clamped`] lists).
    pub fn params(&self) -> &TrackParams {
        &self.params
    }

    /// The parameters [`Tracker::new`] was given outside their ranges, each with the value
    /// given and the range it was clamped into; empty for valid parameters.
    pub fn clamped(&self) -> &[ParamError] {
        &self.clamped[..self.clamped_len]
    }

    /// Reports of the last update.
    pub fn reports(&self) -> &[TrackReport] {
        &self.reports
    }

    /// Observations dropped so far because every track slot was taken (or beyond the
    /// per-frame capacity given to [`Tracker::new`]).
    pub fn dropped(&self) -> u32 {
        self.dropped
    }

    /// Observations of the last update that were dropped for the same reasons as
    /// [`Tracker::dropped`] (0 when the track store had room).
    pub fn dropped_last(&self) -> u16 {
        self.dropped_last
    }

    /// Confirmed tracks dropped so far because their place showed bare table.
    pub fn removed(&self) -> u32 {
        self.removed
    }

    /// Restarts every track's averaging window (e.g. when the table frame was replaced, so
    /// that poses in the old and new board coordinates are not averaged together).
    pub fn restart_filters(&mut self) {
        for t in self.tracks.iter_mut() {
            t.len = 0;
            t.suspect = None;
        }
    }

    /// Forgets every track (e.g. after the camera was moved).
    pub fn clear(&mut self) {
        self.tracks.clear();
        self.reports.clear();
    }

    fn gate(&self, t: &Track) -> f32 {
        let g = self
            .params
            .gate_px
            .max(self.params.gate_sides * crate::quad::mean_side(&t.last.corners));
        if t.missed > 0 {
            2.0 * g
        } else {
            g
        }
    }

    /// Feeds one frame's observations without the frame: a missed tag's place cannot be
    /// judged, so every missed track keeps the plain `occluded_frames` limit. Allocates nothing.
    pub fn update(&mut self, observations: &[Observation]) -> &[TrackReport] {
        self.update_in(observations, None)
    }

    /// Feeds one frame's observations with the grey frame they came from, which resting
    /// tracks learn their surroundings from and missed tracks are judged in (covered or
    /// removed, see [`crate::cover`]); returns the confirmed tracks. Allocates nothing.
    pub fn update_in(
        &mut self,
        observations: &[Observation],
        view: Option<&GrayView>,
    ) -> &[TrackReport] {
        let n = observations.len().min(self.assignment.capacity());
        let mut dropped = observations.len() - n;
        let observations = &observations[..n];
        self.assignment.clear();
        self.assignment.resize(n, None);
        for t in self.tracks.iter_mut() {
            t.matched = false;
        }
        // Greedy assignment, nearest pair first, same ID and within the gate only.
        loop {
            let mut best: Option<(usize, usize, f32)> = None;
            for (oi, obs) in observations.iter().enumerate() {
                if self.assignment[oi].is_some() {
                    continue;
                }
                let c = crate::quad::centre(&obs.corners);
                for (ti, t) in self.tracks.iter().enumerate() {
                    if t.matched || t.id != obs.id {
                        continue;
                    }
                    let tc = crate::quad::centre(&t.last.corners);
                    let d = libm::hypotf(c[0] - tc[0], c[1] - tc[1]);
                    if d < self.gate(t) && best.is_none_or(|b| d < b.2) {
                        best = Some((oi, ti, d));
                    }
                }
            }
            let Some((oi, ti, _)) = best else { break };
            self.assignment[oi] = Some(ti);
            self.tracks[ti].matched = true;
        }
        for (oi, obs) in observations.iter().enumerate() {
            if let Some(ti) = self.assignment[oi] {
                let params = self.params;
                let t = &mut self.tracks[ti];
                let moved: f32 = obs
                    .corners
                    .iter()
                    .zip(t.last.corners.iter())
                    .map(|(a, b)| libm::hypotf(a[0] - b[0], a[1] - b[1]))
                    .sum();
                t.lifted_bits = (t.lifted_bits << 1) | u8::from(obs.lifted);
                if moved <= params.move_px && !obs.lifted {
                    t.still = t.still.saturating_add(1);
                } else {
                    t.still = 0;
                }
                if obs.lifted || (t.surround.is_valid() && !t.surround.is_near(&obs.corners)) {
                    // Another place (or off the table): what was learnt is not around it.
                    // A quad misfitted under a half cover stays near and keeps it.
                    t.surround.forget();
                }
                if t.still >= SETTLE_FRAMES {
                    if let Some(v) = view {
                        t.surround.learn(v, &obs.corners);
                    }
                }
                t.observe(obs, &params);
                t.missed = 0;
                t.bare_run = 0;
                t.unknown_run = 0;
                t.hits = t.hits.saturating_add(1);
                if t.hits >= params.confirm_frames {
                    t.confirmed = true;
                }
            }
        }
        // Another tag resting where a missed one lay (its centre within half a side, on the
        // table, still for SETTLE_FRAMES frames): the missed one was taken away and the other
        // laid in its place, since a tag does not rest under another. A tag slid across
        // the place on its way elsewhere is not resting there and replaces nothing.
        for i in 0..self.tracks.len() {
            let t = &self.tracks[i];
            if t.matched || !t.confirmed {
                continue;
            }
            let c = crate::quad::centre(&t.last.corners);
            let half = 0.5 * crate::quad::mean_side(&t.last.corners);
            let id = t.id;
            let replaced = self.tracks.iter().any(|u| {
                let uc = crate::quad::centre(&u.last.corners);
                u.matched
                    && u.id != id
                    && u.still >= SETTLE_FRAMES
                    && !u.last.lifted
                    && libm::hypotf(uc[0] - c[0], uc[1] - c[1]) < half
            });
            self.tracks[i].replaced = replaced;
        }
        // Tracks not seen: tentative ones go, confirmed ones turn occluded and stay while
        // their place shows a cover; bare table (or the time limit) drops them.
        let params = self.params;
        let mut removed = 0;
        self.tracks.retain_mut(|t| {
            if t.matched {
                return true;
            }
            if !t.confirmed {
                return false;
            }
            t.missed = t.missed.saturating_add(1);
            t.suspect = None;
            if t.replaced {
                removed += 1;
                return false;
            }
            let look = view.map_or(Look::Unknown, |v| t.surround.judge(v));
            match look {
                Look::Bare => t.bare_run = t.bare_run.saturating_add(1),
                Look::Covered => {
                    t.bare_run = 0;
                    t.unknown_run = 0;
                }
                Look::Unknown => {
                    t.bare_run = 0;
                    t.unknown_run = t.unknown_run.saturating_add(1);
                }
            }
            if t.bare_run >= params.removed_frames {
                removed += 1;
                return false;
            }
            t.unknown_run <= t.unjudged_hold(&params) && t.missed <= params.occluded_max_frames
        });
        self.removed += removed;
        // Unmatched observations start tentative tracks, unless they duplicate a track of
        // the same ID that this frame already updated: the same tag seen twice, so within
        // half a side of it (two tags of one ID laid edge to edge are a side apart, which
        // can be less than the gate when the camera is far).
        for (oi, obs) in observations.iter().enumerate() {
            if self.assignment[oi].is_some() || obs.known_only {
                continue;
            }
            let c = crate::quad::centre(&obs.corners);
            let duplicate = self.tracks.iter().any(|t| {
                let tc = crate::quad::centre(&t.last.corners);
                t.matched
                    && t.id == obs.id
                    && libm::hypotf(c[0] - tc[0], c[1] - tc[1])
                        < 0.5 * crate::quad::mean_side(&t.last.corners)
            });
            if duplicate {
                continue;
            }
            if self.tracks.len() >= self.params.max_tracks {
                dropped += 1;
                continue;
            }
            let number = self.free_number();
            let mut t = Track::new(number, obs);
            if self.params.confirm_frames <= 1 {
                t.confirmed = true;
            }
            // Room checked above (`max_tracks` is the list's capacity).
            let _ = self.tracks.push(t);
        }
        self.dropped = self.dropped.saturating_add(dropped as u32);
        self.dropped_last = dropped.min(u16::MAX as usize) as u16;
        self.reports.clear();
        for t in self.tracks.iter().filter(|t| t.confirmed) {
            let state = if t.missed > 0 {
                TrackState::Occluded
            } else if t.last.lifted {
                TrackState::Lifted
            } else {
                TrackState::Seen
            };
            // Quality fades over the time the track may still be held.
            let hold = if t.surround.is_valid() {
                params.occluded_max_frames
            } else {
                t.unjudged_hold(&params)
            };
            let fade = 1.0 - t.missed as f32 / (hold as f32 + 1.0);
            // At most one report per track: the lists hold as many.
            let _ = self.reports.push(TrackReport {
                track: t.number,
                id: t.id,
                state,
                corners: t.last.corners,
                pose: t.last.pose,
                planar: t.output,
                quality: (t.last.quality * fade).clamp(0.0, 1.0),
                resting: t.len > 1 && t.missed == 0,
                missed: t.missed,
            });
        }
        &self.reports
    }

    /// The next track number, round-robin below [`TRACK_NUMBERS`], that no live track
    /// holds. One is always free: a track is only started while fewer than `max_tracks`
    /// (at most [`TRACK_NUMBERS`]) are live.
    fn free_number(&mut self) -> u16 {
        for _ in 0..TRACK_NUMBERS {
            let n = self.next_number;
            self.next_number = (n + 1) % TRACK_NUMBERS as u16;
            if !self.tracks.iter().any(|t| t.number == n) {
                return n;
            }
        }
        // Unreachable while tracks.len() < TRACK_NUMBERS; a shared number beats a panic.
        self.next_number
    }
}

/// `value` moved into `range` (to its nearer end when outside).
fn clamp<T: Copy + PartialOrd>(value: T, range: &RangeInclusive<T>) -> T {
    if value < *range.start() {
        *range.start()
    } else if value > *range.end() {
        *range.end()
    } else {
        value
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Num;
    use alloc::vec;
    use alloc::vec::Vec;

    /// A tag of 20 px side centred on (`x`, `y`), seen cleanly.
    fn obs(id: u16, x: f32, y: f32) -> Observation {
        Observation {
            id,
            corners: [
                [x - 10.0, y - 10.0],
                [x + 10.0, y - 10.0],
                [x + 10.0, y + 10.0],
                [x - 10.0, y + 10.0],
            ],
            pose: None,
            planar: None,
            lifted: false,
            quality: 1.0,
            known_only: false,
        }
    }

    /// Who occupies a place: the tag, frames left in view, and the track number once reported.
    #[derive(Clone, Copy)]
    enum Place {
        Empty {
            wait: u32,
        },
        Tag {
            id: u16,
            left: u32,
            number: Option<u16>,
        },
        Gone {
            id: u16,
            number: Option<u16>,
        },
    }

    #[test]
    fn thousand_tracks_keep_unique_numbers_below_256() {
        let params = TrackParams::default();
        let mut tr = Tracker::boxed(params, 32).unwrap();
        // 20 places 120 px apart (wider than an occluded track's 80 px gate); places 0..4
        // hold a tag for the whole run, so the numbers wrap around them several times.
        let centre = |k: usize| (60.0 + 120.0 * (k % 5) as f32, 60.0 + 120.0 * (k / 5) as f32);
        let mut places = [Place::Empty { wait: 0 }; 20];
        for (k, p) in places.iter_mut().enumerate().take(4) {
            *p = Place::Tag {
                id: k as u16,
                left: u32::MAX,
                number: None,
            };
        }
        // Deterministic, so a failure replays.
        let mut rng = trax_testkit::XorShift64::new(0x9E37_79B9_7F4A_7C15);
        let mut started = 4usize;
        let mut ended = 0usize;
        let mut max_live = 0usize;
        let mut max_number = 0u16;
        let mut frames = 0u32;
        while ended < 1000 {
            frames += 1;
            assert!(
                frames < 20_000,
                "only {ended} tracks ended in {frames} frames"
            );
            let mut seen = vec![];
            for (k, p) in places.iter_mut().enumerate() {
                let (x, y) = centre(k);
                match *p {
                    Place::Empty { wait } if wait > 0 => *p = Place::Empty { wait: wait - 1 },
                    Place::Empty { .. } if rng.below(4) == 0 => {
                        let id = rng.below(13) as u16;
                        *p = Place::Tag {
                            id,
                            left: 2 + rng.below(60) as u32,
                            number: None,
                        };
                        started += 1;
                        seen.push(obs(id, x, y));
                    }
                    Place::Tag { id, left, number } => {
                        if left == 0 {
                            *p = Place::Gone { id, number };
                        } else {
                            *p = Place::Tag {
                                id,
                                left: left - 1,
                                number,
                            };
                            seen.push(obs(id, x, y));
                        }
                    }
                    _ => {}
                }
            }
            let reports = tr.update(&seen);
            max_live = max_live.max(reports.len());
            let mut numbers: Vec<u16> = reports.iter().map(|r| r.track).collect();
            numbers.sort_unstable();
            let n = numbers.len();
            numbers.dedup();
            assert_eq!(
                numbers.len(),
                n,
                "frame {frames}: shared numbers in {reports:?}"
            );
            for (k, p) in places.iter_mut().enumerate() {
                let (x, y) = centre(k);
                let at = reports.iter().find(|r| {
                    let c = crate::quad::centre(&r.corners);
                    libm::hypotf(c[0] - x, c[1] - y) < 1.0
                });
                match (*p, at) {
                    (Place::Tag { id, left, number }, Some(r)) => {
                        assert_eq!(r.id, id, "frame {frames}, place {k}");
                        assert!((r.track as usize) < TRACK_NUMBERS, "{r:?}");
                        assert!(number.is_none_or(|n| n == r.track), "frame {frames}: {k}");
                        max_number = max_number.max(r.track);
                        *p = Place::Tag {
                            id,
                            left,
                            number: Some(r.track),
                        };
                    }
                    (Place::Tag { left, .. }, None) => {
                        // Only the first frame of a tag is unreported (confirm_frames 2).
                        assert!(left == u32::MAX || left > 0, "frame {frames}: place {k}");
                    }
                    (Place::Gone { id, number }, Some(r)) => {
                        assert_eq!((r.id, Some(r.track)), (id, number), "frame {frames}");
                        assert_eq!(r.state, TrackState::Occluded);
                    }
                    (Place::Gone { .. }, None) => {
                        ended += 1;
                        // Empty long enough that a new tag here cannot be the old track.
                        *p = Place::Empty { wait: 2 };
                    }
                    (Place::Empty { .. }, r) => assert!(r.is_none(), "frame {frames}: {k}"),
                }
            }
        }
        // The residents kept the numbers they were given in frame 2.
        for (k, p) in places.iter().enumerate().take(4) {
            assert!(
                matches!(p, Place::Tag { number: Some(n), .. } if *n == k as u16),
                "place {k}"
            );
        }
        assert!(started >= 1000 && max_live >= 10, "{started} {max_live}");
        assert_eq!(max_number, 255, "numbers wrapped through the whole range");
        assert_eq!(tr.dropped(), 0);
    }

    #[test]
    fn defaults_are_valid_and_edges_are_checked() {
        let d = TrackParams::default();
        assert_eq!(d.validate(), Ok(()));
        let at = |p: TrackParams| p.validate().map_err(|e| e.field);
        assert_eq!(
            at(TrackParams {
                max_tracks: 256,
                ..d
            }),
            Ok(())
        );
        assert_eq!(
            TrackParams {
                max_tracks: 257,
                ..d
            }
            .validate(),
            Err(ParamError {
                field: "max_tracks",
                value: Num::Int(257),
                min: Num::Int(1),
                max: Num::Int(256),
            })
        );
        assert_eq!(
            at(TrackParams {
                confirm_frames: 0,
                ..d
            }),
            Err("confirm_frames")
        );
        assert_eq!(
            at(TrackParams {
                removed_frames: 16,
                ..d
            }),
            Err("removed_frames")
        );
        assert_eq!(at(TrackParams { window: 65, ..d }), Err("window"));
        assert_eq!(
            at(TrackParams {
                gate_px: f32::NAN,
                ..d
            }),
            Err("gate_px")
        );
        assert_eq!(
            at(TrackParams {
                gate_sides: -0.5,
                ..d
            }),
            Err("gate_sides")
        );
        assert_eq!(
            at(TrackParams {
                move_px: 100.5,
                ..d
            }),
            Err("move_px")
        );
    }

    #[test]
    fn out_of_range_track_params_are_clamped_and_listed() {
        let tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        assert!(tr.clamped().is_empty());
        let tr = Tracker::boxed(
            TrackParams {
                max_tracks: 1000,
                window: 0,
                ..TrackParams::default()
            },
            8,
        )
        .unwrap();
        assert_eq!((tr.params().max_tracks, tr.params().window), (256, 1));
        let listed: Vec<_> = tr.clamped().iter().map(|e| (e.field, e.value)).collect();
        assert_eq!(
            listed,
            [("max_tracks", Num::Int(1000)), ("window", Num::Int(0))]
        );
        assert_eq!(
            alloc::format!("{}", tr.clamped()[0]),
            "max_tracks = 1000 is out of range: use 1..=256"
        );
    }
}
