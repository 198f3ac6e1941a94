//! The frame budget: how much work that grows with the picture's content one frame may take.
//!
//! Thresholding costs the same on every frame; what follows does not. A wood-grain table, a
//! newspaper or a dim, noisy room leaves many borders that are nearly quads and many holes
//! that no tag explains, and each can be decoded, opened as a second-chance window or read
//! as a covered tag. Each of those stages takes its share of a [`Budget`] fixed at start-up
//! (from the profile, through [`crate::params::Limits::budget`]), counted in cheap units:
//! decodes, windows and window pixels, partial reads, known-track searches. When a stage's
//! share is spent it stops for the frame; [`Spent`] says what each stage took and which
//! stopped, in the detector's [`crate::detector::FrameStats`]. The stages spend where tags
//! are likeliest first (second chances: holes of a tag's shape before the rest, see
//! [`crate::rescue`]; known tracks: the most recently seen first).

/// Per-frame shares of the stages whose cost grows with the picture's content.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Quads decoded in the first pass (step 3), in border order.
    pub decodes: u16,
    /// Second-chance windows opened (step 5).
    pub windows: u16,
    /// Pixels of all the frame's second-chance windows together (step 5); seeds that are not
    /// of a tag's shape get at most a third of it.
    pub window_pixels: u32,
    /// Work of all the frame's second-chance windows together (step 5), in border steps:
    /// the borders followed and traced round each seed, and a step for every
    /// [`crate::rescue::THRESHOLD_PIXELS_PER_STEP`] pixels thresholded (a window over wood
    /// grain or print crosses far more borders than one over a plain table).
    pub window_border_pixels: u32,
    /// Border pixels traced in the whole frame, its first pass (step 2) and its second-chance
    /// windows together (their work, as in `window_border_pixels`): the windows get what the
    /// first pass left of it, at most `window_border_pixels`. The first pass itself always
    /// traces the whole frame.
    pub border_pixels: u32,
    /// Borders walked for the straight stretches of a bitten quad (step 4, the first pass's
    /// borders and broken rings; then step 5, the second-chance windows' borders that fit no
    /// quad, with what step 4 left).
    pub bitten_borders: u16,
    /// Rough quads read through a cover: of bitten borders (steps 4 and 5, shared as
    /// `bitten_borders` is) and round interiors (step 6, with what is left); those that fail
    /// the quick look ([`crate::partial::band_darker`]) are not counted.
    pub partial_reads: u16,
    /// Holes that no tag explains looked at for the tag round them (step 6,
    /// [`crate::interior`]), the largest first, each with at most one read through a cover
    /// taken from what steps 4 and 5 left of `partial_reads`.
    pub interiors: u16,
    /// Reads spent searching for missed tracks: at their predicted place (the pipeline's
    /// [`crate::detector::Detector::find_known`] calls, one or two a track) and on the unread
    /// borders near it ([`crate::detector::Detector::find_known_near`], one a quad tried).
    pub known_searches: u16,
}

impl Budget {
    /// The default shares, set on the tuning frames (plain, covered and textured): no plain
    /// tuning frame decodes more than 23 quads (128 leave room for a crowded table); no
    /// window after a frame's 18th found a tag (24 windows); four of the largest
    /// second-chance windows (160 x 160) and 32,000 border steps of window work find every
    /// tag that windows tracing their whole image found within 16,000 traced pixels, and one
    /// edge tag more (24,000 lose a cover frame's tag on a dark table, where the borders round
    /// each seed run round the table); 32 bitten borders and 16 partial reads (those past the
    /// quick look) find 200 of the 335 corner-hidden tags of 16 cover frames a lighting, where
    /// 48 and 16 find 205 at 4 % more instructions on the textured tuning frames. A frame's
    /// 48,000 border pixels leave the windows their full share on every plain tuning frame
    /// (whose first pass traces 31,700 at most) and find every tag the windows found without
    /// it on the textured ones, where a first pass over print traces up to 44,000 (40,000
    /// lost a tag there when it was set). Six interiors find as many of the tuning cover
    /// frames' tags as eight (227 of their 335 corner-hidden tags), four two fewer.
    pub const DEFAULT: Budget = Budget {
        decodes: 128,
        windows: 24,
        window_pixels: 4 * 160 * 160,
        window_border_pixels: 32_000,
        border_pixels: 48_000,
        bitten_borders: 32,
        partial_reads: 16,
        interiors: 6,
        known_searches: 6,
    };
}

impl Default for Budget {
    fn default() -> Self {
        Budget::DEFAULT
    }
}

/// What one frame's stages took of the [`Budget`], and which stopped on it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Spent {
    /// Quads decoded in the first pass.
    pub decodes: u16,
    /// Second-chance windows opened.
    pub windows: u16,
    /// Pixels of those windows.
    pub window_pixels: u32,
    /// Border pixels traced in those windows.
    pub window_border_pixels: u32,
    /// Borders walked for bitten quads.
    pub bitten_borders: u16,
    /// Partial reads made (steps 4, 5 and 6).
    pub partial_reads: u16,
    /// Holes looked at for the tag round them (step 6).
    pub interiors: u16,
    /// Known-track searches made.
    pub known_searches: u16,
    /// Stages that stopped with work left because their share was spent.
    pub stopped: Stopped,
}

/// The stages that ran out of their share in one frame (some tags may be missing).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stopped {
    /// The first pass left quads undecoded.
    pub decodes: bool,
    /// Second-chance seeds were left without a window.
    pub windows: bool,
    /// Bitten borders were left unwalked or their quads unread.
    pub partial_reads: bool,
    /// Holes that no tag explains were left unlooked at for a tag round them, or their quads
    /// unread.
    pub interiors: bool,
    /// Missed tracks were left unsearched.
    pub known_searches: bool,
}

impl Stopped {
    /// Whether any stage stopped.
    pub fn any(&self) -> bool {
        self.decodes || self.windows || self.partial_reads || self.interiors || self.known_searches
    }
}
