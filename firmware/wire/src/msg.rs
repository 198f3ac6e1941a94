//! Message types: what the board reports and what the host asks, with their quantisation.
//!
//! Field order here is byte order on the wire (postcard serialises struct fields in
//! declaration order and enum variants by index), so reordering anything is a protocol change
//! that needs a new [`crate::PROTOCOL_VERSION`].

use heapless::{String, Vec};
use serde::{Deserialize, Serialize};

use crate::Config;

/// Most tags in one [`Frame`]: `trax_model`'s limit, re-exported here for the wire's users.
pub use trax_model::limits::MAX_TAGS;
/// Most codes in the [`Hello`] dictionary.
pub const MAX_CODES: usize = 32;
/// Longest dictionary family name in bytes.
pub const MAX_FAMILY_LEN: usize = 16;
/// Longest firmware version string in bytes.
pub const MAX_VERSION_LEN: usize = 24;
/// Longest [`Log`] text in bytes (UTF-8).
pub const MAX_LOG_LEN: usize = 96;
/// Most codec bytes in one [`PreviewChunk`]: sized so that a chunk packet
/// ([`crate::preview::PREVIEW_PACKET_MAX`] bytes) and a 16-tag [`Frame`] fit together in one
/// frame period of a 115200 baud UART (docs/wire.md section 11.5).
pub const PREVIEW_DATA_MAX: usize = 96;

/// Most problems one [`Setup`] lists.
pub const MAX_SETUP_PROBLEMS: usize = 8;
/// Fitted edge blur (Gaussian sigma, 0.01 px) above which a frame is out of focus.
pub const SETUP_BLUR_LIMIT_CENTI_PX: u16 = 180;

/// Planar position step: 0.1 mm per unit.
pub const MM_PER_UNIT: f32 = 0.1;
/// Angle step: 0.01 degree per unit.
pub const DEG_PER_UNIT: f32 = 0.01;

/// Units per millimetre (the reciprocal of [`MM_PER_UNIT`]; multiplying is exact for 10).
const UNITS_PER_MM: f32 = 10.0;
/// Units per degree.
const UNITS_PER_DEG: f32 = 100.0;

/// `value * per_unit` rounded to nearest, halves away from zero; `None` outside `lo..=hi`
/// or NaN.
fn quantise(value: f32, per_unit: f32, lo: i32, hi: i32) -> Option<i32> {
    let scaled = value * per_unit;
    // NaN fails both comparisons; the bounds keep the cast exact.
    if !(scaled >= lo as f32 - 0.5 && scaled <= hi as f32 + 0.5) {
        return None;
    }
    let rounded = if scaled >= 0.0 {
        scaled + 0.5
    } else {
        scaled - 0.5
    } as i32;
    Some(rounded.clamp(lo, hi))
}

/// One message, either direction; the variant index is the first payload byte.
// Without alloc a Box is not available; a Frame is the common case anyway, so every Msg
// pays its size (about 1.2 kB), which the board and host hold one or two of at a time.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Msg {
    /// Board -> host, on start and on request: who is talking and how it sees.
    Hello(Hello),
    /// Board -> host, once per processed camera frame.
    Frame(Frame),
    /// Board -> host, when the table frame is found or moves.
    Board(Board),
    /// Board -> host, about once a second.
    Stats(Stats),
    /// Board -> host: a short human-readable message.
    Log(Log),
    /// Board -> host: answer to [`Msg::Ping`] with the same value.
    Pong(u32),
    /// Board -> host: the parameters in use (answer to GetConfig and SetConfig).
    Config(Config),
    /// Host -> board: liveness check; the board answers [`Msg::Pong`] with the same value.
    Ping(u32),
    /// Host -> board: ask for [`Msg::Config`].
    GetConfig,
    /// Host -> board: apply these parameters; the board answers with [`Msg::Config`].
    SetConfig(Config),
    /// Host -> board: start streaming frames (the board may also stream from power-on).
    Start,
    /// Host -> board: stop streaming frames.
    Stop,
    /// Host -> board: send camera previews at this rate and size (protocol 3).
    PreviewRequest(PreviewRequest),
    /// Board -> host: one piece of a camera preview (protocol 3).
    PreviewChunk(PreviewChunk),
    /// Board -> host: set-up figures of the frame a preview was taken from, sent after the
    /// preview's last chunk and never for an abandoned preview (protocol 3).
    Setup(Setup),
}

/// Identity and optics of the camera box.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hello {
    /// Protocol version the board speaks (same as the packet header byte).
    pub protocol: u8,
    /// Firmware version, e.g. "0.1.0".
    pub firmware: String<MAX_VERSION_LEN>,
    /// Image width in pixels.
    pub width: u16,
    /// Image height in pixels.
    pub height: u16,
    /// Focal length x in pixels.
    pub fx: f32,
    /// Focal length y in pixels.
    pub fy: f32,
    /// Principal point x in pixels (centre of the top-left pixel is 0).
    pub cx: f32,
    /// Principal point y in pixels.
    pub cy: f32,
    /// Distortion k1, k2, p1, p2, k3 (OpenCV order).
    pub dist: [f32; 5],
    /// Tag side length (outer black square) in millimetres.
    pub tag_size_mm: f32,
    /// Dictionary family name, e.g. "trax9".
    pub family: String<MAX_FAMILY_LEN>,
    /// The dictionary's 9-bit codes; a tag's ID is its index here.
    pub codes: Vec<u16, MAX_CODES>,
}

/// Tags seen in one camera frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Frame {
    /// Frame counter, +1 per processed frame (wraps); gaps mean dropped frames.
    pub seq: u32,
    /// Capture timestamp in microseconds on the board's monotonic clock.
    pub capture_us: u64,
    /// Time from capture to report in microseconds.
    pub processing_us: u32,
    /// The tracked tags, at most [`MAX_TAGS`].
    pub tags: Vec<TagEntry, MAX_TAGS>,
}

/// How a tracked tag was last observed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TagState {
    /// Detected in this frame.
    Seen,
    /// Not detected now, but believed still in place (a hand over it); pose is the last one.
    Occluded,
    /// Detected off the table plane (held in the air).
    Lifted,
    /// Not detected now, and it was moving when it vanished (protocol 5): most likely
    /// carried off in a hand, so its pose is the last one and stale, not a resting place
    /// (docs/wire.md 4.4.1). It is held and dropped as an occluded tag is; seen again, it is
    /// [`TagState::Seen`].
    InHand,
}

/// How much of a tag the pose of a [`TagEntry`] was measured from, when not all of it
/// (protocol 5): a tag under a finger is found from the visible parts of its border.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Cover {
    /// Bit i set: corner i (TL, TR, BR, BL, docs/tag-spec.md) was not measured but
    /// inferred from its two sides; bits 4..=7 are always 0.
    pub hidden_corners: u8,
    /// Share of the border outline measured, percent 0..=100.
    pub outline_seen: u8,
}

/// The `hidden_corners` bits that name a corner.
pub const HIDDEN_CORNERS_MASK: u8 = 0x0F;

impl Cover {
    /// The cover of a measurement, `None` for a full view (no corner hidden, 100 % of the
    /// outline seen), which is how the wire says it; bits above the four corners are
    /// dropped and a share above 100 is taken as 100.
    pub fn new(hidden_corners: u8, outline_seen: u8) -> Option<Self> {
        let c = Cover {
            hidden_corners: hidden_corners & HIDDEN_CORNERS_MASK,
            outline_seen: outline_seen.min(100),
        };
        (c.hidden_corners != 0 || c.outline_seen < 100).then_some(c)
    }

    /// Whether it may be sent: corner bits only, a share of at most 100, and not a full
    /// view (that is `None`); a received cover failing it is
    /// [`crate::DecodeError::Malformed`].
    pub fn is_valid(&self) -> bool {
        self.hidden_corners & !HIDDEN_CORNERS_MASK == 0
            && self.outline_seen <= 100
            && (self.hidden_corners != 0 || self.outline_seen < 100)
    }

    /// Corners inferred rather than measured (0..=4).
    pub fn hidden_count(&self) -> u32 {
        (self.hidden_corners & HIDDEN_CORNERS_MASK).count_ones()
    }
}

/// One tracked tag in a [`Frame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TagEntry {
    /// Dictionary index (the tag's ID).
    pub id: u8,
    /// Track number, unique among live tracks and kept for the track's life (a freed number
    /// is reused later); tells apart tags with one ID.
    pub track: u8,
    /// How the tag was observed.
    pub state: TagState,
    /// Pose on the board when the table frame is known and the tag lies on it.
    pub planar: Option<PlanarPose>,
    /// Camera-frame pose, sent only when not implied by [`Board`] + `planar`
    /// (lifted tags, or no board known).
    pub camera: Option<CameraPose>,
    /// Detection quality, 0 (barely) to 255 (perfect).
    pub quality: u8,
    /// How much of the tag the pose was measured from (for an occluded or in-hand tag, its
    /// last measurement); `None` when it was measured in full, one byte on the wire
    /// (protocol 5).
    pub cover: Option<Cover>,
}

impl TagEntry {
    /// Whether every field may be sent: the cover, if any, is [`Cover::is_valid`].
    pub fn is_valid(&self) -> bool {
        self.cover.is_none_or(|c| c.is_valid())
    }
}

/// A tag's position and heading in the board frame (x toward UR, y toward LL, origin UL).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PlanarPose {
    /// Tag centre x in 0.1 mm.
    pub x: i16,
    /// Tag centre y in 0.1 mm.
    pub y: i16,
    /// Heading in 0.01 degree, -18000..=18000 as the box sends it: angle from board +x to
    /// the tag's x axis, measured toward board +y (atan2 of the tag x axis in board
    /// coordinates). A decoded value outside the range is taken as is: it is the same
    /// heading as itself plus or minus 36000.
    pub theta: i16,
}

impl PlanarPose {
    /// Quantises millimetres and degrees (any angle, wrapped); `None` if x or y leave
    /// +-3276.7 mm or anything is NaN.
    pub fn from_mm_deg(x_mm: f32, y_mm: f32, theta_deg: f32) -> Option<Self> {
        let mut wrapped = theta_deg % 360.0;
        if wrapped > 180.0 {
            wrapped -= 360.0;
        } else if wrapped < -180.0 {
            wrapped += 360.0;
        }
        Some(PlanarPose {
            x: quantise(x_mm, UNITS_PER_MM, i16::MIN as i32, i16::MAX as i32)? as i16,
            y: quantise(y_mm, UNITS_PER_MM, i16::MIN as i32, i16::MAX as i32)? as i16,
            theta: quantise(wrapped, UNITS_PER_DEG, -18000, 18000)? as i16,
        })
    }

    /// Position in millimetres.
    pub fn mm(&self) -> [f32; 2] {
        [self.x as f32 * MM_PER_UNIT, self.y as f32 * MM_PER_UNIT]
    }

    /// Heading in degrees.
    pub fn deg(&self) -> f32 {
        self.theta as f32 * DEG_PER_UNIT
    }
}

/// A rigid transform into the camera frame (x right, y down, z forward), quantised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct CameraPose {
    /// Rotation vector (axis times angle) in 0.01 degree per component, each within +-18000
    /// as the box sends it; a decoded vector beyond that is taken as is (still a rotation).
    pub rot: [i16; 3],
    /// Translation in 0.1 mm.
    pub t: [i32; 3],
}

impl CameraPose {
    /// Quantises a rotation vector in radians (norm <= pi) and a translation in millimetres;
    /// `None` on NaN or out-of-range values.
    pub fn from_rotvec_mm(rotvec_rad: [f32; 3], t_mm: [f32; 3]) -> Option<Self> {
        let deg = 180.0 / core::f32::consts::PI;
        let mut rot = [0i16; 3];
        for (out, r) in rot.iter_mut().zip(rotvec_rad) {
            *out = quantise(r * deg, UNITS_PER_DEG, -18000, 18000)? as i16;
        }
        let mut t = [0i32; 3];
        for (out, v) in t.iter_mut().zip(t_mm) {
            // +-100 m keeps the f32 -> i32 conversion exact enough; no table is that large.
            *out = quantise(v, UNITS_PER_MM, -1_000_000, 1_000_000)?;
        }
        Some(CameraPose { rot, t })
    }

    /// Rotation vector in radians.
    pub fn rotvec_rad(&self) -> [f32; 3] {
        let rad = core::f32::consts::PI / 180.0 * DEG_PER_UNIT;
        self.rot.map(|r| r as f32 * rad)
    }

    /// Translation in millimetres.
    pub fn t_mm(&self) -> [f32; 3] {
        self.t.map(|v| v as f32 * MM_PER_UNIT)
    }
}

/// The table frame: where the board is and how large it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Board {
    /// Camera-from-board transform (board frame origin at the UL board tag).
    pub camera_from_board: CameraPose,
    /// Board corners in the board frame, 0.1 mm: UL (the origin), UR, LR, LL.
    pub corners: [[i32; 2]; 4],
}

/// Health of the camera box, averaged over the last report period.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Stats {
    /// Processed frames per second, in 0.01 fps.
    pub fps_centi: u16,
    /// Camera frames dropped since start.
    pub frames_dropped: u32,
    /// Host -> board packets rejected since start.
    pub link_errors: u32,
    /// Mean processing time per frame, microseconds.
    pub processing_us: u32,
    /// Mean capture-to-send latency, microseconds.
    pub latency_us: u32,
    /// Frames since start in which the detector decoded its tags-per-frame limit and left
    /// the rest of the frame undecoded (protocol 2).
    pub frames_tags_limit: u32,
    /// Frames since start in which the contour store was full (protocol 2).
    pub frames_contours_limit: u32,
    /// Frames since start in which the contour point arena was full (protocol 2).
    pub frames_points_limit: u32,
    /// Tag detections since start that no track took because every track slot was in use
    /// (protocol 2).
    pub tags_untracked: u32,
    /// Tracked tags since start left out of a [`Frame`] because it holds at most
    /// [`MAX_TAGS`] (protocol 2).
    pub tags_unsent: u32,
    /// Preview packets (chunks and Setups) since start that the box's writer dropped because
    /// its queue was full (protocol 4).
    pub previews_dropped: u32,
    /// Previews since start that the box abandoned because one of their packets was dropped:
    /// no further chunk and no Setup of them was sent (protocol 4).
    pub previews_abandoned: u32,
}

/// Severity of a [`Log`] message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LogLevel {
    /// Something failed.
    Error,
    /// Something is wrong but work goes on.
    Warn,
    /// Normal events.
    Info,
    /// Detail for developers.
    Debug,
}

/// A short message from the board.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Log {
    /// Severity.
    pub level: LogLevel,
    /// UTF-8 text, at most [`MAX_LOG_LEN`] bytes.
    pub text: String<MAX_LOG_LEN>,
}

impl Log {
    /// A log message; text longer than [`MAX_LOG_LEN`] bytes is cut at a character boundary.
    pub fn new(level: LogLevel, text: &str) -> Self {
        let mut end = text.len().min(MAX_LOG_LEN);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut s = String::new();
        // Cannot fail: `end` bytes fit by construction.
        let _ = s.push_str(&text[..end]);
        Log { level, text: s }
    }
}

/// How often the board sends a camera preview.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PreviewRate {
    /// No previews; a preview being sent is abandoned (its remaining chunks are not sent).
    Off,
    /// One preview of the next camera frame, then [`PreviewRate::Off`].
    Once,
    /// A preview every this many milliseconds, each started no earlier than the last one's
    /// final chunk was sent (so 0 means "as fast as the link allows").
    EveryMs(u32),
}

/// How far the board shrinks the camera frame for a preview (box filter, section 11.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PreviewSize {
    /// A quarter of the width and height: 160 x 120 from 640 x 480.
    Quarter,
    /// Half the width and height: 320 x 240 from 640 x 480.
    Half,
    /// The frame as captured: 640 x 480.
    Full,
}

impl PreviewSize {
    /// The divisor of width and height: 4, 2 or 1.
    pub const fn divisor(self) -> usize {
        match self {
            PreviewSize::Quarter => 4,
            PreviewSize::Half => 2,
            PreviewSize::Full => 1,
        }
    }

    /// Preview width and height for a camera frame of `width` x `height` (each side divided
    /// and rounded down: the last columns and rows that do not fill a block are left out).
    pub const fn dims(self, width: usize, height: usize) -> (usize, usize) {
        (width / self.divisor(), height / self.divisor())
    }
}

/// Host -> board: which previews to send. Every value is valid; the newest request replaces
/// the earlier one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PreviewRequest {
    /// How often.
    pub rate: PreviewRate,
    /// How large (applies from the next preview on).
    pub size: PreviewSize,
}

/// How a preview's pixels are turned into bytes (docs/wire.md section 11.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum PreviewCodec {
    /// One byte per pixel, rows top to bottom, each left to right.
    Raw,
    /// Lossless: MED (LOCO-I) prediction, 8 gradient contexts, adaptive Rice codes.
    MedRice,
}

/// Board -> host: one chunk of a camera preview. The chunks of a preview share every field
/// but `index` and `data`; their `data` in index order is the codec stream.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct PreviewChunk {
    /// Preview number, +1 per preview (wraps): tells one preview's chunks from the next's.
    pub id: u8,
    /// This chunk's place, `0..count`.
    pub index: u16,
    /// Chunks in this preview, at least 1.
    pub count: u16,
    /// Preview width in pixels, at least 1.
    pub width: u16,
    /// Preview height in pixels, at least 1.
    pub height: u16,
    /// How `data` encodes the pixels.
    pub codec: PreviewCodec,
    /// [`Frame::seq`] of the camera frame the preview was taken from, so the host can draw
    /// that frame's tags over it.
    pub seq: u32,
    /// This chunk's part of the codec stream, 1 to [`PREVIEW_DATA_MAX`] bytes.
    pub data: Vec<u8, PREVIEW_DATA_MAX>,
}

impl PreviewChunk {
    /// Whether the header is usable: `count >= 1`, `index < count`, width and height at
    /// least 1 and `data` not empty; a received chunk failing it is
    /// [`crate::DecodeError::Malformed`].
    pub fn is_valid(&self) -> bool {
        self.count >= 1
            && self.index < self.count
            && self.width >= 1
            && self.height >= 1
            && !self.data.is_empty()
    }
}

/// Which corner of the board a board tag marks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BoardCorner {
    /// The upper-left tag (the board's origin; the profile's `board_ul`).
    UpperLeft,
    /// The upper-right tag (`board_ur`).
    UpperRight,
    /// The lower-right tag (`board_lr`).
    LowerRight,
}

impl BoardCorner {
    /// The three corners in the order of the profile's `board_ul`, `board_ur`, `board_lr`.
    pub const ALL: [BoardCorner; 3] = [
        BoardCorner::UpperLeft,
        BoardCorner::UpperRight,
        BoardCorner::LowerRight,
    ];

    /// "upper-left", "upper-right" or "lower-right".
    pub fn name(self) -> &'static str {
        match self {
            BoardCorner::UpperLeft => "upper-left",
            BoardCorner::UpperRight => "upper-right",
            BoardCorner::LowerRight => "lower-right",
        }
    }
}

/// A value in hundredths shown in tenths, rounded to nearest with halves up, in integers so
/// every implementation prints the same digits (docs/wire.md 11.8): 265 -> "2.7",
/// 225 -> "2.3", 180 -> "1.8".
struct Tenths(u16);

impl core::fmt::Display for Tenths {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let t = (u32::from(self.0) + 5) / 10;
        write!(f, "{}.{}", t / 10, t % 10)
    }
}

/// One problem with how the box is set up; [`core::fmt::Display`] gives the sentence a
/// user reads, with the fix (the box's `doctor --preview` and the host print the same).
/// Numbers are rounded in integers, halves up: blur to 0.1 px, the clipped share to 1 %.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SetupProblem {
    /// A board tag was not found in the frame.
    BoardTagMissing {
        /// Which corner.
        corner: BoardCorner,
        /// Its ID in the box's profile.
        id: u16,
    },
    /// The tags' edges are blurred beyond [`SETUP_BLUR_LIMIT_CENTI_PX`].
    OutOfFocus {
        /// The fitted blur (Gaussian sigma) in 0.01 px.
        blur_centi_px: u16,
    },
    /// Too much of the frame is clipped at white, or the tags' paper is washed out.
    OverExposed {
        /// Share of the frame at 250 or above, in 0.1 %.
        clipped_white_permille: u16,
        /// The tags' paper level (0-255), when tags were found.
        paper: Option<u8>,
    },
    /// The frame is too dark to read tags well.
    TooDark {
        /// The 99th percentile grey level.
        p99: u8,
    },
    /// No tag at all was found, so focus cannot be judged.
    NoTags,
}

impl core::fmt::Display for SetupProblem {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            SetupProblem::BoardTagMissing { corner, id } => write!(
                f,
                "the {} board tag (ID {id}) is not in view: move the camera back or higher \
                 until all three board tags are in the picture; if it is in the picture, \
                 uncover it or give it more light",
                corner.name()
            ),
            SetupProblem::OutOfFocus { blur_centi_px } => write!(
                f,
                "the camera is out of focus (tag edges blurred by {} px, sharp is under \
                 {}): turn the lens ring slowly until this figure is smallest",
                Tenths(blur_centi_px),
                Tenths(SETUP_BLUR_LIMIT_CENTI_PX)
            ),
            SetupProblem::OverExposed {
                clipped_white_permille,
                paper,
            } => {
                write!(
                    f,
                    "the picture is over-exposed ({} % of it is pure white",
                    (u32::from(clipped_white_permille) + 5) / 10
                )?;
                if let Some(p) = paper {
                    write!(f, ", the tags' paper reads {p} of 255")?;
                }
                write!(
                    f,
                    "): lower the exposure (`[camera] exposure` in the profile), or move the \
                     lamp so it does not shine on the table from above"
                )
            }
            SetupProblem::TooDark { p99 } => write!(
                f,
                "the picture is too dark (the brightest paper reads {p99} of 255): add light \
                 or raise the exposure (`[camera] exposure` in the profile)"
            ),
            SetupProblem::NoTags => write!(
                f,
                "no tag is in view: put the board tags on the table under the camera, or \
                 check the lens cap, the focus and the light"
            ),
        }
    }
}

/// Board -> host: how well the box is set up, judged on the full-resolution camera frame a
/// preview was taken from (sent after that preview's last chunk, and by `doctor`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Setup {
    /// [`Frame::seq`] of the judged frame.
    pub seq: u32,
    /// Median fitted blur of the tags' outer edges (Gaussian sigma) in 0.01 px; `None`
    /// without tags. Sharp webcam images give 50-120.
    pub blur_centi_px: Option<u16>,
    /// Share of pixels at 250 or above, in 0.1 %.
    pub clipped_white_permille: u16,
    /// Share of pixels at 5 or below, in 0.1 %.
    pub clipped_black_permille: u16,
    /// The 99th percentile grey level: about the brightest paper in view.
    pub p99: u8,
    /// Median paper level just outside the tags found; `None` without tags.
    pub paper: Option<u8>,
    /// Share of pixels in each of 16 bins of 16 grey levels (bin k: 16k..=16k+15), 0.1 %.
    pub histogram_permille: [u16; 16],
    /// Whether the upper-left, upper-right and lower-right board tags were found.
    pub board_seen: [bool; 3],
    /// Tags found in the frame.
    pub tags_seen: u16,
    /// What to fix, most important first; empty when the box is set up well.
    pub problems: Vec<SetupProblem, MAX_SETUP_PROBLEMS>,
}
