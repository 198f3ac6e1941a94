//! Set-up checks on one camera frame: is it in focus, is it exposed right, are the board
//! tags in view; and a plain sentence with the fix for each problem.
//!
//! The box judges the full-resolution frame (a preview is too small to judge focus), so
//! `traxbox doctor --preview` and the host's set-up view (which receives the result over
//! the wire) say the same thing.
//!
//! - Focus: the blur of the tags' outer edges. Profiles across the four sides of every
//!   tag the tracker found are averaged (which cancels the noise) and fitted with a
//!   blurred step; the figure is the fitted Gaussian sigma in pixels. A sharp webcam
//!   image gives 0.5-1.2 px; above [`BLUR_LIMIT_PX`] the tags are read less reliably.
//! - Exposure: a 16-bin histogram, the share of pixels clipped at white (>= 250) and at
//!   black (<= 5), and the paper level of the tags found.
//! - Board: which of the three board tags were found.

use trax_model::tag::centre;
use trax_tracker::table::Roles;
use trax_tracker::GrayView;

/// Fitted edge blur (Gaussian sigma, px) above which the frame counts as out of focus.
pub const BLUR_LIMIT_PX: f32 = trax_wire::SETUP_BLUR_LIMIT_CENTI_PX as f32 / 100.0;
/// Share of the frame at white (>= 250) above which the frame counts as over-exposed.
pub const CLIPPED_LIMIT: f32 = 0.08;
/// Paper level (0-255) of the tags found at or above which their paper counts as washed out.
pub const PAPER_WASHED_OUT: f32 = 245.0;
/// Brightest level (99th percentile) below which the frame counts as too dark.
pub const DARK_LIMIT: u8 = 40;

/// A tag the tracker found in the frame: its ID and corners (TL, TR, BR, BL, pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeenTag {
    /// Dictionary ID.
    pub id: u16,
    /// Corners in pixels, in docs/tag-spec.md order.
    pub corners: [[f32; 2]; 4],
}

pub use trax_wire::{BoardCorner, SetupProblem as Problem};

/// Focus figure of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Focus {
    /// Median fitted edge blur (Gaussian sigma, px) over the tags found; `None` without tags.
    pub blur_px: Option<f32>,
    /// How many tags gave a usable edge profile.
    pub tags: u16,
}

/// Exposure figures of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exposure {
    /// Pixel counts in 16 bins of 16 grey levels (bin k holds levels 16k..16k+15).
    pub histogram: [u32; 16],
    /// Share of pixels at 250 or above (clipped white), 0..=1.
    pub clipped_white: f32,
    /// Share of pixels at 5 or below (clipped black), 0..=1.
    pub clipped_black: f32,
    /// The 99th percentile level: about the brightest paper in view.
    pub p99: u8,
    /// Median paper level (0-255) just outside the tags found; `None` without tags.
    pub paper: Option<f32>,
}

/// Everything the set-up view shows about one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SetupReport {
    /// Focus figure.
    pub focus: Focus,
    /// Exposure figures.
    pub exposure: Exposure,
    /// Whether each board tag (upper-left, upper-right, lower-right) was found.
    pub board_seen: [bool; 3],
    /// How many tags were found in all.
    pub tags_seen: u16,
    /// The problems, most important first (empty when the box is set up well).
    pub problems: Vec<Problem>,
}

/// Judges one frame: `tags` are what the tracker found in it, `board` the board tags' IDs.
pub fn check(view: &GrayView, tags: &[SeenTag], board: Roles) -> SetupReport {
    let exposure = exposure(view, tags);
    let focus = focus(view, tags);
    let ids = [board.board_ul, board.board_ur, board.board_lr];
    let board_seen = ids.map(|id| tags.iter().any(|t| t.id == id));
    let mut problems = Vec::new();
    if exposure.p99 < DARK_LIMIT {
        problems.push(Problem::TooDark { p99: exposure.p99 });
    }
    let washed = exposure.paper.is_some_and(|p| p >= PAPER_WASHED_OUT);
    if exposure.clipped_white > CLIPPED_LIMIT || washed {
        problems.push(Problem::OverExposed {
            clipped_white_permille: permille(exposure.clipped_white),
            paper: exposure.paper.map(level),
        });
    }
    match focus.blur_px {
        Some(b) if b > BLUR_LIMIT_PX => problems.push(Problem::OutOfFocus {
            blur_centi_px: centi(b),
        }),
        Some(_) => {}
        None => problems.push(Problem::NoTags),
    }
    for (k, corner) in BoardCorner::ALL.into_iter().enumerate() {
        if !board_seen[k] {
            problems.push(Problem::BoardTagMissing { corner, id: ids[k] });
        }
    }
    SetupReport {
        focus,
        exposure,
        board_seen,
        tags_seen: tags.len().min(u16::MAX as usize) as u16,
        problems,
    }
}

impl SetupReport {
    /// The report as the wire's [`trax_wire::Setup`] for the frame `seq` (the first
    /// [`trax_wire::MAX_SETUP_PROBLEMS`] problems).
    pub fn to_wire(&self, seq: u32) -> trax_wire::Setup {
        let total: u32 = self.exposure.histogram.iter().sum::<u32>().max(1);
        let histogram_permille = self
            .exposure
            .histogram
            .map(|n| permille(n as f32 / total as f32));
        let mut problems = trax_wire::heapless::Vec::new();
        for p in self.problems.iter().take(trax_wire::MAX_SETUP_PROBLEMS) {
            // Cannot fail: at most MAX_SETUP_PROBLEMS are taken.
            let _ = problems.push(*p);
        }
        trax_wire::Setup {
            seq,
            blur_centi_px: self.focus.blur_px.map(centi),
            clipped_white_permille: permille(self.exposure.clipped_white),
            clipped_black_permille: permille(self.exposure.clipped_black),
            p99: self.exposure.p99,
            paper: self.exposure.paper.map(level),
            histogram_permille,
            board_seen: self.board_seen,
            tags_seen: self.tags_seen,
            problems,
        }
    }
}

/// Pixels to 0.01 px, saturating.
fn centi(px: f32) -> u16 {
    (px * 100.0).round().clamp(0.0, u16::MAX as f32) as u16
}

/// A share 0..=1 to 0.1 %.
fn permille(share: f32) -> u16 {
    (share * 1000.0).round().clamp(0.0, 1000.0) as u16
}

/// A grey level to a byte.
fn level(v: f32) -> u8 {
    v.round().clamp(0.0, 255.0) as u8
}

/// Histogram, clipped shares, 99th percentile and the tags' paper level.
fn exposure(view: &GrayView, tags: &[SeenTag]) -> Exposure {
    let mut fine = [0u32; 256];
    for y in 0..view.height() {
        for x in 0..view.width() {
            fine[view.get(x, y) as usize] += 1;
        }
    }
    let total = (view.width() * view.height()).max(1) as f32;
    let mut histogram = [0u32; 16];
    for (level, &n) in fine.iter().enumerate() {
        histogram[level / 16] += n;
    }
    let white: u32 = fine[250..].iter().sum();
    let black: u32 = fine[..=5].iter().sum();
    let mut p99 = 255u8;
    let mut below = 0u32;
    for (level, &n) in fine.iter().enumerate() {
        below += n;
        if below as f32 >= 0.99 * total {
            p99 = level as u8;
            break;
        }
    }
    let mut papers: Vec<f32> = tags.iter().filter_map(|t| paper_level(view, t)).collect();
    Exposure {
        histogram,
        clipped_white: white as f32 / total,
        clipped_black: black as f32 / total,
        p99,
        paper: median(&mut papers),
    }
}

/// The brightest of the quiet-zone samples around a tag (its paper), if any lie in the frame.
fn paper_level(view: &GrayView, t: &SeenTag) -> Option<f32> {
    let c = centre(&t.corners);
    let mut best: Option<f32> = None;
    for k in 0..4 {
        let a = t.corners[k];
        let b = t.corners[(k + 1) % 4];
        // Half-way along the side, 4 % of the side beyond it: inside the 10 % quiet zone.
        let m = [(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5];
        let p = [m[0] + (m[0] - c[0]) * 0.08, m[1] + (m[1] - c[1]) * 0.08];
        if let Some(v) = sample(view, p) {
            best = Some(best.map_or(v, |b: f32| b.max(v)));
        }
    }
    best
}

/// Median fitted edge blur over the tags.
fn focus(view: &GrayView, tags: &[SeenTag]) -> Focus {
    let mut blurs: Vec<f32> = tags.iter().filter_map(|t| edge_blur(view, t)).collect();
    let n = blurs.len();
    Focus {
        blur_px: median(&mut blurs),
        tags: n.min(u16::MAX as usize) as u16,
    }
}

/// Most samples in one edge profile (10 px each way at 4 samples per pixel).
const PROFILE_LEN: usize = 81;
/// Samples per pixel along an edge profile.
const PROFILE_STEP: f32 = 0.25;

/// Fits a blurred step to the averaged profile across the tag's outer edges; the fitted
/// Gaussian sigma in pixels, or `None` when the tag is too small or too close to the border.
fn edge_blur(view: &GrayView, t: &SeenTag) -> Option<f32> {
    let side = (0..4)
        .map(|k| dist(t.corners[k], t.corners[(k + 1) % 4]))
        .fold(f32::MAX, f32::min);
    // The profile reaches 9 % of the side each way: inside the border (20 %, with the slot
    // 8-12 % in from the top edge, avoided below) and inside the 10 % quiet zone.
    let reach = (0.09 * side).min(10.0);
    if reach < 2.0 {
        return None;
    }
    let n = (2.0 * reach / PROFILE_STEP) as usize + 1;
    let mut profile = [0f32; PROFILE_LEN];
    let n = n.min(profile.len());
    let mut count = 0u32;
    let c = centre(&t.corners);
    for k in 0..4 {
        let a = t.corners[k];
        let b = t.corners[(k + 1) % 4];
        let len = dist(a, b);
        let dir = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let mut normal = [-dir[1], dir[0]];
        let mid = [(a[0] + b[0]) * 0.5, (a[1] + b[1]) * 0.5];
        if (mid[0] - c[0]) * normal[0] + (mid[1] - c[1]) * normal[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        // Along the side away from the corners and from the slot (the middle 36 %).
        for s in [0.14f32, 0.2, 0.26, 0.74, 0.8, 0.86] {
            let base = [a[0] + (b[0] - a[0]) * s, a[1] + (b[1] - a[1]) * s];
            let mut row = [0f32; PROFILE_LEN];
            let mut ok = true;
            for (i, r) in row.iter_mut().enumerate().take(n) {
                let d = -reach + i as f32 * PROFILE_STEP;
                match sample(view, [base[0] + normal[0] * d, base[1] + normal[1] * d]) {
                    Some(v) => *r = v,
                    None => {
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                for i in 0..n {
                    profile[i] += row[i];
                }
                count += 1;
            }
        }
    }
    if count < 8 {
        return None;
    }
    for p in profile.iter_mut().take(n) {
        *p /= count as f32;
    }
    fit_step(&profile[..n], reach)
}

/// Least-squares fit of `a + b * Phi(d / sigma)` over sigma (grid, then refined); `None`
/// when the profile has no contrast.
fn fit_step(profile: &[f32], reach: f32) -> Option<f32> {
    let profile = &profile[..profile.len().min(PROFILE_LEN)];
    let lo = profile.iter().cloned().fold(f32::MAX, f32::min);
    let hi = profile.iter().cloned().fold(f32::MIN, f32::max);
    if hi - lo < 8.0 {
        return None;
    }
    let sse = |sigma: f32| -> f32 {
        // Linear least squares for a and b given the step shape.
        let (mut sx, mut sy, mut sxx, mut sxy) = (0f32, 0f32, 0f32, 0f32);
        let m = profile.len() as f32;
        let mut shape = [0f32; PROFILE_LEN];
        for (i, x) in shape.iter_mut().enumerate().take(profile.len()) {
            *x = phi((-reach + i as f32 * PROFILE_STEP) / sigma);
        }
        let shape = &shape[..profile.len()];
        for (x, y) in shape.iter().zip(profile) {
            sx += x;
            sy += y;
            sxx += x * x;
            sxy += x * y;
        }
        let det = m * sxx - sx * sx;
        if det.abs() < 1e-9 {
            return f32::MAX;
        }
        let b = (m * sxy - sx * sy) / det;
        let a = (sy - b * sx) / m;
        shape
            .iter()
            .zip(profile)
            .map(|(x, y)| (a + b * x - y) * (a + b * x - y))
            .sum()
    };
    let mut best = (f32::MAX, 0.0f32);
    let mut sigma = 0.2f32;
    while sigma <= 8.0 {
        let e = sse(sigma);
        if e < best.0 {
            best = (e, sigma);
        }
        sigma += 0.1;
    }
    // Refine around the grid minimum.
    let (mut lo_s, mut hi_s) = ((best.1 - 0.1).max(0.1), best.1 + 0.1);
    for _ in 0..20 {
        let m1 = lo_s + (hi_s - lo_s) / 3.0;
        let m2 = hi_s - (hi_s - lo_s) / 3.0;
        if sse(m1) < sse(m2) {
            hi_s = m2;
        } else {
            lo_s = m1;
        }
    }
    Some((lo_s + hi_s) * 0.5)
}

/// The standard normal cumulative distribution.
fn phi(x: f32) -> f32 {
    0.5 * (1.0 + libm::erff(x / core::f32::consts::SQRT_2))
}

/// Bilinear sample, `None` outside the frame.
fn sample(view: &GrayView, p: [f32; 2]) -> Option<f32> {
    let max_x = view.width() as f32 - 1.0;
    let max_y = view.height() as f32 - 1.0;
    if !(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= max_x && p[1] <= max_y) {
        return None;
    }
    Some(view.sample(p[0], p[1]))
}

fn dist(a: [f32; 2], b: [f32; 2]) -> f32 {
    ((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1])).sqrt()
}

fn median(v: &mut [f32]) -> Option<f32> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    Some(v[v.len() / 2])
}

/// Height in pixels of the text panel under the frame in [`annotate`]'s picture.
const PANEL_LINE: u32 = 12;

/// The frame as an RGB picture for `traxbox doctor --preview`: every tag found outlined
/// (board tags blue, others green) with its ID, and under the frame the figures and one
/// line per problem (wrapped), so the picture alone says what to fix.
pub fn annotate(
    view: &GrayView,
    tags: &[SeenTag],
    board: Roles,
    report: &SetupReport,
) -> image::RgbImage {
    let (w, h) = (view.width() as u32, view.height() as u32);
    let cols = (w / 8).max(1) as usize;
    let mut lines = vec![summary(report)];
    for p in &report.problems {
        lines.extend(wrap(&format!("- {p}"), cols));
    }
    if report.problems.is_empty() {
        lines.push("no problem: the box is set up well".to_string());
    }
    let panel = PANEL_LINE * lines.len() as u32 + 4;
    let mut img = image::RgbImage::new(w, h + panel);
    for y in 0..h {
        for x in 0..w {
            let v = view.get(x as usize, y as usize);
            img.put_pixel(x, y, image::Rgb([v, v, v]));
        }
    }
    let ids = [board.board_ul, board.board_ur, board.board_lr];
    for t in tags {
        let colour = if ids.contains(&t.id) {
            [40, 120, 255]
        } else {
            [40, 220, 60]
        };
        for k in 0..4 {
            line(&mut img, t.corners[k], t.corners[(k + 1) % 4], colour);
        }
        // The top-left corner gets a dot, so the tag's orientation shows.
        let c = t.corners[0];
        for dy in -2..=2 {
            for dx in -2..=2 {
                put(&mut img, c[0] as i32 + dx, c[1] as i32 + dy, [255, 60, 40]);
            }
        }
        let m = centre(&t.corners);
        text(
            &mut img,
            m[0] as i32 - 8,
            m[1] as i32 - 4,
            &t.id.to_string(),
            [255, 230, 0],
        );
    }
    for (k, l) in lines.iter().enumerate() {
        let colour = if k == 0 {
            [255, 255, 255]
        } else {
            [255, 200, 120]
        };
        text(
            &mut img,
            2,
            (h + 2 + PANEL_LINE * k as u32) as i32,
            l,
            colour,
        );
    }
    img
}

/// One line of figures: focus, exposure, board tags.
pub fn summary(r: &SetupReport) -> String {
    let focus = match r.focus.blur_px {
        Some(b) => format!("blur {b:.1} px"),
        None => "blur ?".to_string(),
    };
    let seen = |k: usize| if r.board_seen[k] { "ok" } else { "MISSING" };
    format!(
        "{} tags, {focus}, white {:.0} %, p99 {}, board UL {} UR {} LR {}",
        r.tags_seen,
        r.exposure.clipped_white * 100.0,
        r.exposure.p99,
        seen(0),
        seen(1),
        seen(2)
    )
}

/// Splits `s` into lines of at most `cols` characters at spaces.
fn wrap(s: &str, cols: usize) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for word in s.split(' ') {
        if !cur.is_empty() && cur.len() + 1 + word.len() > cols {
            out.push(core::mem::take(&mut cur));
            cur.push_str("  ");
        }
        if !cur.is_empty() && !cur.ends_with("  ") {
            cur.push(' ');
        }
        cur.push_str(word);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn put(img: &mut image::RgbImage, x: i32, y: i32, rgb: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, image::Rgb(rgb));
    }
}

fn line(img: &mut image::RgbImage, a: [f32; 2], b: [f32; 2], rgb: [u8; 3]) {
    let n = (dist(a, b).ceil() as usize).clamp(1, 4096);
    for i in 0..=n {
        let t = i as f32 / n as f32;
        let x = a[0] + (b[0] - a[0]) * t;
        let y = a[1] + (b[1] - a[1]) * t;
        put(img, x.round() as i32, y.round() as i32, rgb);
    }
}

fn text(img: &mut image::RgbImage, x: i32, y: i32, s: &str, rgb: [u8; 3]) {
    use font8x8::UnicodeFonts;
    for (i, ch) in s.chars().enumerate() {
        let glyph = font8x8::BASIC_FONTS
            .get(ch)
            .or_else(|| font8x8::BASIC_FONTS.get('?'))
            .unwrap_or([0; 8]);
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) != 0 {
                    put(img, x + 8 * i as i32 + col, y + row as i32, rgb);
                }
            }
        }
    }
}
