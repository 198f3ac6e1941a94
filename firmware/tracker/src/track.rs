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
//! - A tag that vanishes while it moves (faster than `in_hand_mm_s` over its last
//!   [`SPEED_FRAMES`] observations) is reported [`TrackState::InHand`], not occluded: the
//!   hand that moved it most likely carries it, so its last pose is no resting place. It is
//!   held and dropped by the same rules as an occluded one and is seen again as any other.
//! - A read with corners inferred from their sides (a partial read under a cover) cannot
//!   tell whether the tag is off the table: the track keeps its last measured state.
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
/// Allowed `in_hand_mm_s` in mm/s: from above the speed a resting tag's pose noise shows
/// (about 2 mm/s over [`SPEED_FRAMES`] at 30 fps) to faster than a card is ever slid
/// (5 m/s, which in effect reports every vanished tag occluded).
pub const IN_HAND_MM_S: RangeInclusive<f32> = 5.0..=5000.0;
/// Observations a track's speed is measured over (from the oldest of them to the newest):
/// 4 are 0.1 s at 30 fps, long enough to average out pose noise, short enough to be the
/// motion the tag vanished in.
pub const SPEED_FRAMES: usize = 4;
/// The frame period [`Tracker::update`] and [`Tracker::update_in`] assume, which are given
/// no time (30 fps); [`Tracker::update_at`] takes the frame's own timestamp.
pub const NOMINAL_FRAME_US: u64 = 33_333;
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
    /// Speed in mm/s, over the tag's last [`SPEED_FRAMES`] observations, above which a tag
    /// that vanishes is reported [`TrackState::InHand`] instead of occluded
    /// ([`IN_HAND_MM_S`], default 50: a tag's own side in a second. A hand sliding or
    /// carrying a card moves it at 100-500 mm/s; a finger's nudge, a card being squared up
    /// and pose noise stay well below). Measured on the table plane when the table frame is
    /// known, else across the camera's view (depth, the noisiest axis, left out).
    pub in_hand_mm_s: f32,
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
            in_hand_mm_s: 50.0,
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
        check("window", self.window, &WINDOW)?;
        check("in_hand_mm_s", self.in_hand_mm_s, &IN_HAND_MM_S)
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
    /// Found only as the tag of the track numbered so, searched for where that track was
    /// predicted ([`crate::detector::Detector::find_known`]): it updates that track (whatever
    /// the distance, if no other observation did) and no other, and never starts one.
    pub known_for: Option<u16>,
    /// Corners inferred from their sides, not measured (bit i: corner i of `corners`);
    /// see [`crate::Detection::hidden_corners`].
    pub hidden_corners: u8,
    /// Share of the border outline measured, percent 0..=100.
    pub outline_seen: u8,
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
    /// Not seen in this frame, and it was moving when it vanished: most likely in a hand,
    /// so the pose and corners (the last known ones) are stale, not a resting place. Held
    /// and dropped as [`TrackState::Occluded`] is; seen again, the track is seen.
    InHand,
}

/// One confirmed track's state after a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackReport {
    /// Track number below [`TRACK_NUMBERS`]: stays the same while the tag is tracked,
    /// unique among live tracks.
    pub track: u16,
    /// Tag ID.
    pub id: u16,
    /// Seen, occluded, lifted or in hand.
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
    /// Corners of the last measurement inferred from their sides (bit i: corner i); this
    /// frame's when seen.
    pub hidden_corners: u8,
    /// Share of the outline the last measurement saw, percent; this frame's when seen.
    pub outline_seen: u8,
    /// Speed over the last [`SPEED_FRAMES`] observations, mm/s, when it could be measured.
    pub speed_mm_s: Option<f32>,
}

/// Where a track's tag was in one observation, for its speed.
#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    /// Planar x, y in mm, or the camera-frame x, y in mm when `planar` is false.
    at: [f32; 2],
    /// Frame time, microseconds.
    us: u64,
    /// `at` is on the table plane.
    planar: bool,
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
    /// Positions of the last [`SPEED_FRAMES`] observations, a ring: `trail_len` of them,
    /// the newest at `trail_head - 1`.
    trail: [Sample; SPEED_FRAMES],
    trail_len: usize,
    trail_head: usize,
    /// Missed, and it was moving when it vanished ([`TrackState::InHand`]).
    in_hand: bool,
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
            trail: [Sample::default(); SPEED_FRAMES],
            trail_len: 0,
            trail_head: 0,
            in_hand: false,
        };
        t.restart(obs);
        t
    }

    /// Notes where `obs` puts the tag at `us`: on the table plane when it has a planar
    /// pose, else across the camera's view; nothing without either.
    fn note_position(&mut self, obs: &Observation, us: u64) {
        let sample = match (obs.planar, obs.pose) {
            (Some(p), _) => Sample {
                at: [p.x_mm, p.y_mm],
                us,
                planar: true,
            },
            (None, Some(pose)) => Sample {
                at: [pose.t[0], pose.t[1]],
                us,
                planar: false,
            },
            (None, None) => return,
        };
        self.trail[self.trail_head] = sample;
        self.trail_head = (self.trail_head + 1) % SPEED_FRAMES;
        self.trail_len = (self.trail_len + 1).min(SPEED_FRAMES);
    }

    /// Speed in mm/s from the oldest to the newest noted position, over the newest run of
    /// positions of one kind (planar or camera); `None` with fewer than two, or no time
    /// between them.
    fn speed_mm_s(&self) -> Option<f32> {
        let at = |k: usize| self.trail[(self.trail_head + SPEED_FRAMES - 1 - k) % SPEED_FRAMES];
        if self.trail_len < 2 {
            return None;
        }
        let newest = at(0);
        let mut oldest = newest;
        for k in 1..self.trail_len {
            let s = at(k);
            if s.planar != newest.planar {
                break;
            }
            oldest = s;
        }
        let dt = newest.us.checked_sub(oldest.us).filter(|&d| d > 0)?;
        let d = libm::hypotf(newest.at[0] - oldest.at[0], newest.at[1] - oldest.at[1]);
        Some(d * 1e6 / dt as f32)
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

/// `obs` as a track whose last observation was `last` takes it: a read with corners
/// inferred from their sides (a partial read under a cover) cannot tell whether the tag is
/// off the table, since its tilt comes from the inferred corners, so the track's last
/// measured state stands. Otherwise a fingertip over a resting card's corner makes it
/// look lifted for a frame, which forgets the table learnt around it and drops it a
/// second later while the hand still covers it.
fn read_height(obs: &Observation, last: &Observation) -> Observation {
    let mut o = *obs;
    if o.hidden_corners != 0 {
        o.lifted = last.lifted;
    }
    o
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
    /// Time of the last update, microseconds.
    now_us: u64,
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
            now_us: 0,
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
    /// judged, so every missed track keeps the plain `occluded_frames` limit. Frames are
    /// taken [`NOMINAL_FRAME_US`] apart. Allocates nothing.
    pub fn update(&mut self, observations: &[Observation]) -> &[TrackReport] {
        self.update_in(observations, None)
    }

    /// Feeds one frame's observations with the grey frame they came from, which resting
    /// tracks learn their surroundings from and missed tracks are judged in (covered or
    /// removed, see [`crate::cover`]); returns the confirmed tracks. Frames are taken
    /// [`NOMINAL_FRAME_US`] apart. Allocates nothing.
    pub fn update_in(
        &mut self,
        observations: &[Observation],
        view: Option<&GrayView>,
    ) -> &[TrackReport] {
        let at = self.now_us.saturating_add(NOMINAL_FRAME_US);
        self.update_at(observations, view, at)
    }

    /// [`Tracker::update_in`] for a frame taken at `timestamp_us` (any monotonic clock in
    /// microseconds), which the tracks' speeds are measured in. Allocates nothing.
    pub fn update_at(
        &mut self,
        observations: &[Observation],
        view: Option<&GrayView>,
        timestamp_us: u64,
    ) -> &[TrackReport] {
        self.now_us = timestamp_us;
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
                    if t.matched || t.id != obs.id || obs.known_for.is_some_and(|k| k != t.number) {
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
        // A card that vanished moving (carried, or pushed faster than it was followed) and
        // is seen again where no track of its ID expects it: the same card, taken over by its
        // track rather than left behind as a ghost beside a new one. Only when exactly one
        // track of that ID vanished moving, so that twin cards keep their own tracks. So is
        // a card that vanished still (a hand came down over it and slid it away under its
        // palm) when its missed track is the only track of its ID at all: no twin is known,
        // and the card cannot be at its old place and here at once.
        for (oi, obs) in observations.iter().enumerate() {
            if self.assignment[oi].is_some() {
                continue;
            }
            if let Some(k) = obs.known_for {
                // Searched for as this track's tag, beyond its gate: a card slid away fast.
                if let Some(ti) = self
                    .tracks
                    .iter()
                    .position(|t| t.number == k && t.id == obs.id && !t.matched)
                {
                    self.assignment[oi] = Some(ti);
                    self.tracks[ti].matched = true;
                }
                continue;
            }
            let missed = |t: &Track| !t.matched && t.confirmed && t.missed > 0 && t.id == obs.id;
            let mut carried = self
                .tracks
                .iter()
                .enumerate()
                .filter(|(_, t)| missed(t) && t.in_hand);
            let mut of_id = self
                .tracks
                .iter()
                .enumerate()
                .filter(|(_, t)| t.id == obs.id);
            let taken = match (carried.next(), carried.next()) {
                (Some((ti, _)), None) => Some(ti),
                _ => match (of_id.next(), of_id.next()) {
                    (Some((ti, t)), None) if missed(t) => Some(ti),
                    _ => None,
                },
            };
            if let Some(ti) = taken {
                self.assignment[oi] = Some(ti);
                self.tracks[ti].matched = true;
            }
        }
        for (oi, obs) in observations.iter().enumerate() {
            if let Some(ti) = self.assignment[oi] {
                let params = self.params;
                let t = &mut self.tracks[ti];
                let obs = &read_height(obs, &t.last);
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
                t.note_position(obs, timestamp_us);
                t.observe(obs, &params);
                t.missed = 0;
                t.in_hand = false;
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
            if t.missed == 1 {
                // It vanished in this frame: moving then, it is most likely in a hand.
                t.in_hand = t.speed_mm_s().is_some_and(|v| v > params.in_hand_mm_s);
            }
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
            if self.assignment[oi].is_some() || obs.known_for.is_some() {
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
            let state = if t.missed > 0 && t.in_hand {
                TrackState::InHand
            } else if t.missed > 0 {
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
                hidden_corners: t.last.hidden_corners,
                outline_seen: t.last.outline_seen,
                speed_mm_s: t.speed_mm_s(),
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
            known_for: None,
            hidden_corners: 0,
            outline_seen: 100,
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

    /// A tag 20 px on a side whose planar pose puts it at (`x_mm`, 100 mm), seen at image
    /// point (`x_mm`, 100) (1 mm a pixel).
    fn on_table(id: u16, x_mm: f32) -> Observation {
        Observation {
            planar: Some(Planar {
                x_mm,
                y_mm: 100.0,
                theta_deg: 0.0,
            }),
            ..obs(id, x_mm, 100.0)
        }
    }

    /// Feeds `frames` frames of a tag moving at `mm_s` (30 fps, from x = 100 mm), then
    /// nothing; returns the tracker and the first report after the tag vanished.
    fn vanish_at_speed(mm_s: f32, frames: u32) -> (Tracker<'static>, TrackReport) {
        let mut tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        let step = mm_s * NOMINAL_FRAME_US as f32 / 1e6;
        for k in 0..frames {
            let r = tr.update(&[on_table(4, 100.0 + step * k as f32)]);
            assert!(k == 0 || r[0].state == TrackState::Seen, "frame {k}: {r:?}");
        }
        let r = tr.update(&[])[0];
        (tr, r)
    }

    #[test]
    fn a_tag_that_vanishes_while_moving_is_in_hand_until_seen_again() {
        // 150 mm/s: 5 mm a frame, within the tracking gate.
        let (mut tr, r) = vanish_at_speed(150.0, 12);
        assert_eq!(r.state, TrackState::InHand, "{r:?}");
        let v = r.speed_mm_s.unwrap();
        assert!((v - 150.0).abs() < 1.0, "{v} mm/s");
        // Its last pose is kept, flagged: it is not a resting place.
        let last = 100.0 + 5.0 * 11.0;
        assert!((r.planar.unwrap().x_mm - last).abs() < 0.01, "{r:?}");
        assert!(!r.resting && r.missed == 1);
        // It stays in hand while missed, and lives as an occluded tag without a frame to
        // judge would: it moved, so it is held as a tag slid under a hand.
        let mut held = 1;
        while let Some(r) = tr.update(&[]).first().copied() {
            assert_eq!(r.state, TrackState::InHand, "{r:?}");
            held += 1;
        }
        assert_eq!(held, usize::from(HANDLED_FRAMES));
        // Seen again near its last place before then: the same track, seen.
        let (mut tr, r) = vanish_at_speed(150.0, 12);
        let number = r.track;
        for _ in 0..20 {
            assert_eq!(tr.update(&[])[0].state, TrackState::InHand);
        }
        let again = tr.update(&[on_table(4, last + 10.0)])[0];
        assert_eq!((again.track, again.state), (number, TrackState::Seen));
        // Still for a while, then covered: occluded, not in hand.
        for _ in 0..SPEED_FRAMES {
            tr.update(&[on_table(4, last + 10.0)]);
        }
        assert_eq!(tr.update(&[])[0].state, TrackState::Occluded);
    }

    /// A card pushed too fast to follow and seen again far from where it vanished is taken
    /// over by its track: one report at the new place, no ghost left in hand where it was.
    /// Two cards of one ID that both vanished moving keep their tracks: the one seen again
    /// starts a new track and neither is guessed.
    #[test]
    fn a_card_that_vanished_moving_is_taken_over_where_it_is_seen_again() {
        let (mut tr, r) = vanish_at_speed(150.0, 12);
        let number = r.track;
        for _ in 0..10 {
            tr.update(&[]);
        }
        // 300 mm on, far outside the gate (20 px tags, 1 mm a pixel).
        let r = tr.update(&[on_table(4, 455.0)]).to_vec();
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!(
            (r[0].track, r[0].state, r[0].id),
            (number, TrackState::Seen, 4)
        );
        assert!((r[0].planar.unwrap().x_mm - 455.0).abs() < 0.01, "{r:?}");

        let mut tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        for k in 0..12 {
            let x = 5.0 * k as f32;
            tr.update(&[on_table(4, 100.0 + x), on_table(4, 600.0 - x)]);
        }
        for _ in 0..3 {
            tr.update(&[]);
        }
        let r = tr.update(&[on_table(4, 900.0)]).to_vec();
        let in_hand = r.iter().filter(|t| t.state == TrackState::InHand).count();
        assert_eq!(in_hand, 2, "{r:?}");
        assert!(
            r.iter().all(|t| t.state != TrackState::Seen),
            "a new track is tentative"
        );
    }

    #[test]
    fn a_card_hidden_still_and_seen_elsewhere_is_taken_over_unless_a_twin_is_tracked() {
        // Resting at x = 100 mm, then hidden (a hand over it) for 40 frames, its place never
        // judged; seen again 190 mm away, far outside the gate.
        let (mut tr, r) = vanish_at_speed(0.0, 12);
        assert_eq!(r.state, TrackState::Occluded);
        let number = r.track;
        for _ in 0..20 {
            tr.update(&[]);
        }
        let r = tr.update(&[on_table(4, 290.0)]).to_vec();
        assert_eq!(r.len(), 1, "one card, one track: {r:?}");
        assert_eq!(
            (r[0].track, r[0].state, r[0].id),
            (number, TrackState::Seen, 4)
        );
        assert!((r[0].planar.unwrap().x_mm - 290.0).abs() < 0.01, "{r:?}");
        // A partial view found as another track's tag never moves a track this way.
        let (mut tr, r) = vanish_at_speed(0.0, 12);
        let mut far = on_table(4, 290.0);
        far.known_for = Some(r.track.wrapping_add(1));
        let r = tr.update(&[far]).to_vec();
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!(r[0].state, TrackState::Occluded);
        assert!((r[0].planar.unwrap().x_mm - 100.0).abs() < 0.01, "{r:?}");
        // Found as this track's own tag (searched for where it was predicted), it does,
        // however far: the search bounds the distance.
        let (mut tr, r0) = vanish_at_speed(0.0, 12);
        let mut far = on_table(4, 290.0);
        far.known_for = Some(r0.track);
        let r = tr.update(&[far]).to_vec();
        assert_eq!(r.len(), 1, "{r:?}");
        assert_eq!((r[0].track, r[0].state), (r0.track, TrackState::Seen));
        assert!((r[0].planar.unwrap().x_mm - 290.0).abs() < 0.01, "{r:?}");

        // Twins: one of ID 4 at 100 mm hidden, the other seen at 600 mm. A third place of
        // ID 4 seen is a new card, not the hidden one moved.
        let mut tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        for _ in 0..12 {
            tr.update(&[on_table(4, 100.0), on_table(4, 600.0)]);
        }
        for _ in 0..5 {
            tr.update(&[on_table(4, 600.0)]);
        }
        let r = tr
            .update(&[on_table(4, 600.0), on_table(4, 300.0)])
            .to_vec();
        let at = |x: f32| {
            r.iter()
                .find(|t| (t.planar.unwrap().x_mm - x).abs() < 0.01)
                .map(|t| t.state)
        };
        assert_eq!(at(100.0), Some(TrackState::Occluded), "{r:?}");
        assert_eq!(at(600.0), Some(TrackState::Seen), "{r:?}");
        assert_eq!(at(300.0), None, "a new track is tentative: {r:?}");
    }

    #[test]
    fn a_tag_that_vanishes_while_still_is_occluded() {
        let (_, r) = vanish_at_speed(0.0, 12);
        assert_eq!(r.state, TrackState::Occluded, "{r:?}");
        assert_eq!(r.speed_mm_s, Some(0.0));
        // Slower than the limit (a finger squaring a card up) is still a resting place.
        let (_, r) = vanish_at_speed(30.0, 12);
        assert_eq!(r.state, TrackState::Occluded, "{r:?}");
        // Without a table frame the speed is taken across the camera's view.
        let mut tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        for k in 0..8 {
            let pose = TagPose {
                r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                t: [10.0 * k as f32, 0.0, 600.0 + 20.0 * (k % 2) as f32],
                reproj_err_px: 0.1,
                ambiguity: 0.0,
            };
            let o = Observation {
                pose: Some(pose),
                ..obs(2, 100.0 + 10.0 * k as f32, 100.0)
            };
            tr.update(&[o]);
        }
        let r = tr.update(&[])[0];
        // 10 mm a frame across the view is 300 mm/s; the depth's jumps count for nothing.
        assert!((r.speed_mm_s.unwrap() - 300.0).abs() < 1.0, "{r:?}");
        assert_eq!(r.state, TrackState::InHand);
    }

    #[test]
    fn speed_is_measured_in_the_frames_own_time() {
        // 5 mm a frame but 100 ms between frames: 50 mm/s, not more than the limit.
        let mut tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        for k in 0..8u64 {
            tr.update_at(&[on_table(1, 100.0 + 5.0 * k as f32)], None, k * 100_000);
        }
        let r = tr.update_at(&[], None, 800_000)[0];
        assert_eq!(r.state, TrackState::Occluded, "{r:?}");
        assert!((r.speed_mm_s.unwrap() - 50.0).abs() < 0.5, "{r:?}");
    }

    #[test]
    fn reports_carry_the_measurements_cover() {
        let mut tr = Tracker::boxed(TrackParams::default(), 8).unwrap();
        let part = Observation {
            hidden_corners: 0b0100,
            outline_seen: 70,
            ..on_table(6, 100.0)
        };
        tr.update(&[on_table(6, 100.0)]);
        let r = tr.update(&[part])[0];
        assert_eq!((r.hidden_corners, r.outline_seen), (0b0100, 70));
        let r = tr.update(&[on_table(6, 100.0)])[0];
        assert_eq!((r.hidden_corners, r.outline_seen), (0, 100));
        // Covered, the report keeps the cover of the pose it carries (the last one).
        tr.update(&[part]);
        let r = tr.update(&[])[0];
        assert_eq!(r.state, TrackState::Occluded);
        assert_eq!((r.hidden_corners, r.outline_seen), (0b0100, 70));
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
        assert_eq!(
            at(TrackParams {
                in_hand_mm_s: 4.0,
                ..d
            }),
            Err("in_hand_mm_s")
        );
        assert_eq!(
            at(TrackParams {
                in_hand_mm_s: f32::NAN,
                ..d
            }),
            Err("in_hand_mm_s")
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
