//! Tracker parameters (units, typical values, effect) and start-up limits, with defaults.

/// Which adaptive threshold turns the grey frame into ink/paper bits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ThresholdMethod {
    /// Wellner's running average along the row, averaged with the row above (DigitalDesk,
    /// CyberCode). Cheap; struggles at hard shadow edges and hot spots.
    Wellner,
    /// Per-tile local minimum and maximum (as AprilTag 3), pixels below `min_contrast` left out.
    /// Robust to dark backgrounds, hot spots, shadow edges and gradients.
    Tiles,
}

/// User-tunable detection parameters; see each field for unit, range and effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Params {
    /// Threshold method. Default [`ThresholdMethod::Tiles`] (measured better on all six
    /// simulator scenarios, see the README).
    pub threshold: ThresholdMethod,
    /// Wellner history length in pixels (the running average covers about this many pixels).
    /// Typical width/8 for text; tags are large dark areas, so the default is width/4 = 160.
    pub wellner_window: u16,
    /// Wellner: a pixel is ink when darker than `100 - wellner_percent` % of the average.
    /// Typical 15; raise for noisy frames.
    pub wellner_percent: u8,
    /// Tile side in pixels for [`ThresholdMethod::Tiles`] (4..=64, default 8). Larger tiles
    /// smooth more but blur thresholds across shadow edges.
    pub tile_size: u16,
    /// Tiles: how many tiles around each tile its minimum and maximum are spread over
    /// (0 = the tile alone, 1 = 3 x 3, default 1). Wider is smoother; narrower keeps a hard
    /// shadow edge from darkening the paper beside it.
    pub tile_spread: u8,
    /// Tiles: where between the local minimum (0) and maximum (100) the threshold sits
    /// (default 40; 50 is used where the contrast is under four times the sensor noise).
    /// Below the middle keeps paper beside a hard shadow line as paper (half_shadow 0.875 at
    /// 50, 0.948 at 40), at the cost of thinner ink in the binary image; the corners are
    /// refined on the grey image either way.
    pub split_percent: u8,
    /// Tiles: the frame is thresholded from its 3 x 3 average when its noise range (the
    /// spread of the quietest quarter of the 8 x 8 tiles, clipped tiles left out; at least
    /// 6 grey levels) reaches this many percent of its edge contrast (the spread that one
    /// tile in twenty reaches): default 18, 0 = never. A dim room needs it, since noise
    /// there breaks thin ink into fragments; a bright frame with the same noise does not,
    /// nor does a dark table, where the tags' paper is the only light. Smoothing costs
    /// about 2 M instructions per frame.
    pub smooth_noise: u8,
    /// Tiles: noise range, in percent of the edge contrast, from which the smoothed frame
    /// is averaged once more (3 x 3 twice, about a 5 x 5 kernel) for the threshold only
    /// (default 40; 255 = never).
    pub smooth_twice: u8,
    /// Grey levels between local minimum and maximum below which pixels are left out
    /// (default 12; raise for very noisy frames, lower for very dim ones).
    pub min_contrast: u8,
    /// Tiles: the local minimum must also be at least this many percent below the local
    /// maximum (default 35). Ink is far darker than paper even after gamma, while smooth
    /// light gradients and sensor noise stay within a few percent: they are left out.
    pub min_contrast_percent: u8,
    /// Smallest quad area in pixels accepted as a tag (the thesis used 1000 at 640x480;
    /// default 150 keeps tags of about 14 px). Smaller means more candidates to test.
    pub min_area_px: u32,
    /// Largest quad area as a fraction of the frame (0..=1, default 0.5).
    pub max_area_frac: f32,
    /// Bit errors corrected when reading the code (0 or 1, default 1).
    pub max_bit_errors: u8,
    /// Smallest difference between the tag's white and black levels in grey levels (default 10).
    pub min_tag_contrast: u8,
    /// Gamma of the camera's tone curve (default 2.2, as webcams' sRGB/BT.709-like output;
    /// 1.0 for a linear sensor). Edges are located in linear light, where a blurred edge is
    /// symmetric; locating them on gamma-encoded levels pulls corners ~0.3 px into the ink.
    pub gamma: f32,
    /// Refine corners from fitted edge lines (default true). Off gives integer polygon corners.
    pub refine_edges: bool,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            threshold: ThresholdMethod::Tiles,
            wellner_window: 160,
            wellner_percent: 15,
            tile_size: 8,
            tile_spread: 1,
            split_percent: 40,
            smooth_noise: 18,
            smooth_twice: 40,
            min_contrast: 12,
            min_contrast_percent: 35,
            min_area_px: 150,
            max_area_frac: 0.5,
            max_bit_errors: 1,
            min_tag_contrast: 10,
            gamma: 2.2,
            refine_edges: true,
        }
    }
}

/// Capacities fixed at start-up; a frame that exceeds one is reported as truncated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Tags reported per frame (default [`MAX_TAGS`]).
    pub max_tags: usize,
    /// Contour points held per frame across all borders (default 2^18).
    pub max_contour_points: usize,
    /// Borders (outer and hole) held per frame (default 8192).
    pub max_contours: usize,
}

/// Default tags per frame: a full game set (3 board, 1 start, 12 track) twice over.
pub const MAX_TAGS: usize = 32;

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_tags: MAX_TAGS,
            max_contour_points: 1 << 18,
            max_contours: 8192,
        }
    }
}
