//! The set-up view's panel: the box's latest [`Setup`] report in, its figures (focus,
//! exposure histogram, board tags) and each problem's sentence as plain text out.

use tiny_skia::Pixmap;

use super::hud::wrap;
use super::{fill_rect, text, Area, Scene, NEXT};
use trax_wire::{BoardCorner, Setup, SETUP_BLUR_LIMIT_CENTI_PX};

/// Colour of a line in the set-up panel, by what it says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineKind {
    /// A heading.
    Title,
    /// A figure that is fine.
    Good,
    /// A figure out of range, or a missing tag.
    Bad,
    /// A problem's sentence (what to fix).
    Problem,
    /// Anything else (waiting, hints).
    Note,
}

impl LineKind {
    fn rgb(self) -> [u8; 3] {
        match self {
            LineKind::Title => [255, 200, 60],
            LineKind::Good => [90, 230, 110],
            LineKind::Bad => [255, 90, 80],
            LineKind::Problem => NEXT,
            LineKind::Note => [200, 200, 210],
        }
    }
}

/// The set-up panel's text, one entry per line before wrapping: what `--setup` shows for
/// `setup` (None: no report yet), with `have_preview` saying whether a preview arrived.
pub fn setup_lines(setup: Option<&Setup>, have_preview: bool) -> Vec<(LineKind, String)> {
    let mut out = vec![(LineKind::Title, "CAMERA SET-UP".to_string())];
    if !have_preview {
        out.push((
            LineKind::Note,
            "no camera preview yet: the box sends one when asked (traxbox with previews)".into(),
        ));
    }
    let Some(s) = setup else {
        out.push((
            LineKind::Note,
            "waiting for the box's set-up report (it follows each preview)".into(),
        ));
        return out;
    };
    out.push((LineKind::Note, format!("judged on frame {}", s.seq)));
    match s.blur_centi_px {
        Some(b) => out.push((
            if b > SETUP_BLUR_LIMIT_CENTI_PX {
                LineKind::Bad
            } else {
                LineKind::Good
            },
            format!(
                "focus: edge blur {:.2} px (sharp under {:.2})",
                f32::from(b) / 100.0,
                f32::from(SETUP_BLUR_LIMIT_CENTI_PX) / 100.0
            ),
        )),
        None => out.push((LineKind::Bad, "focus: no tags to judge it on".into())),
    }
    let paper = s.paper.map(|p| format!(", paper {p}")).unwrap_or_default();
    out.push((
        LineKind::Note,
        format!(
            "exposure: clipped white {:.1} %, black {:.1} %, p99 {}{paper}",
            f32::from(s.clipped_white_permille) / 10.0,
            f32::from(s.clipped_black_permille) / 10.0,
            s.p99
        ),
    ));
    for (i, c) in BoardCorner::ALL.iter().enumerate() {
        let seen = s.board_seen[i];
        out.push((
            if seen { LineKind::Good } else { LineKind::Bad },
            format!(
                "board tag {}: {}",
                c.name(),
                if seen { "visible" } else { "MISSING" }
            ),
        ));
    }
    out.push((LineKind::Note, format!("tags seen: {}", s.tags_seen)));
    if s.problems.is_empty() {
        out.push((LineKind::Good, "no problems: the box is set up well".into()));
    } else {
        out.push((LineKind::Title, format!("{} to fix:", s.problems.len())));
        for p in &s.problems {
            out.push((LineKind::Problem, format!("- {p}")));
        }
    }
    out
}

/// Draws the set-up panel into `area`: the lines of [`setup_lines`] wrapped to the panel
/// and the exposure histogram as 16 bars.
pub(super) fn draw(p: &mut Pixmap, area: Area, scene: &Scene<'_>) {
    let (x, mut y) = (area.x as i32, area.y as i32 + 4);
    let cols = (area.w as usize / 8).max(8);
    let mut lines = setup_lines(scene.setup, scene.preview.is_some());
    if let Some(l) = scene.preview_loss {
        lines.push((LineKind::Bad, l.to_string()));
    }
    for (i, (kind, line)) in lines.iter().enumerate() {
        let scale = if i == 0 { 2 } else { 1 };
        for chunk in wrap(line, if scale == 2 { cols / 2 } else { cols }) {
            text::draw(p, x, y, scale, kind.rgb(), &chunk);
            y += 10 * scale as i32;
        }
        y += 2;
        // The histogram goes under the exposure line.
        if line.starts_with("exposure:") {
            if let Some(s) = scene.setup {
                y += 4;
                y = histogram(p, x as f32, y as f32, area.w, &s.histogram_permille) as i32 + 6;
            }
        }
    }
}

/// 16 bars of the histogram (0.1 % each), the tallest 60 px; returns the bottom edge.
fn histogram(p: &mut Pixmap, x: f32, y: f32, w: f32, h: &[u16; 16]) -> f32 {
    let top = f32::from(h.iter().copied().max().unwrap_or(0).max(1));
    let bar_w = (w / 16.0).floor().max(2.0);
    let full = 60.0;
    fill_rect(
        p,
        Area {
            x,
            y,
            w: bar_w * 16.0,
            h: full,
        },
        [36, 36, 44],
        255,
    );
    for (i, &v) in h.iter().enumerate() {
        let bh = (f32::from(v) / top * full).round();
        let grey = (i * 16 + 8) as u8;
        let rgb = if i == 15 && v > 0 {
            [255, 90, 80]
        } else {
            [grey.max(60), grey.max(60), grey.max(60)]
        };
        fill_rect(
            p,
            Area {
                x: x + i as f32 * bar_w,
                y: y + full - bh,
                w: bar_w - 1.0,
                h: bh,
            },
            rgb,
            255,
        );
    }
    y + full
}
