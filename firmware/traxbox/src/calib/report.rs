//! The calibration's report: the fitted lens and the views' poses and corners in; each
//! view's reprojection errors, the image's coverage by corners and warnings about weak
//! input out.

use super::lens::Lens;
use super::refine::Work;
use super::{ViewFit, FRONTAL_DEG};
use nalgebra::Vector3;

/// Columns of the coverage grid laid over the image.
const GRID_COLS: usize = 8;
/// Rows of the coverage grid.
const GRID_ROWS: usize = 6;
/// Which cells of the coverage grid hold a corner, row-major.
pub(super) type Cells = [bool; GRID_COLS * GRID_ROWS];

/// Each view's fit through `lens` (`names[i]` names `work[i]`), and the grid cells of a
/// `w` x `h` image that its corners reach.
pub(super) fn view_fits(
    names: &[&str],
    work: &[Work],
    lens: &Lens,
    w: f64,
    h: f64,
) -> (Vec<ViewFit>, Cells) {
    let mut fits = Vec::with_capacity(work.len());
    let mut cells = [false; GRID_COLS * GRID_ROWS];
    for (name, wv) in names.iter().zip(work) {
        let r = wv.pose.rotation();
        let t = Vector3::from(wv.pose.t);
        let (mut s, mut m, mut mx) = (0.0, 0usize, 0.0f64);
        for (p, &a) in wv.pts.iter().zip(&wv.active) {
            if !a {
                continue;
            }
            let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
            let e = (q[0] - p.1[0]).hypot(q[1] - p.1[1]);
            s += e * e;
            m += 1;
            mx = mx.max(e);
            let gx = ((p.1[0] / w * GRID_COLS as f64) as usize).min(GRID_COLS - 1);
            let gy = ((p.1[1] / h * GRID_ROWS as f64) as usize).min(GRID_ROWS - 1);
            cells[gy * GRID_COLS + gx] = true;
        }
        fits.push(ViewFit {
            name: name.to_string(),
            points: m,
            dropped: wv.active.iter().filter(|a| !**a).count(),
            rms_px: (s / m.max(1) as f64).sqrt(),
            max_px: mx,
            pose: wv.pose,
        });
    }
    (fits, cells)
}

/// Fraction of the grid's cells that hold a corner (0..=1).
pub(super) fn coverage(cells: &Cells) -> f64 {
    cells.iter().filter(|c| **c).count() as f64 / cells.len() as f64
}

/// Warnings about weak input: corners missing from much of the image or from its corners,
/// few tilted views (`tilted` of them), views that fit far worse than the `rms_px` overall.
pub(super) fn warnings(cells: &Cells, tilted: usize, fits: &[ViewFit], rms_px: f64) -> Vec<String> {
    let coverage = coverage(cells);
    let mut warnings = Vec::new();
    let last_row = (GRID_ROWS - 1) * GRID_COLS;
    let corner_cells = [
        (0, "top-left"),
        (GRID_COLS - 1, "top-right"),
        (last_row, "bottom-left"),
        (last_row + GRID_COLS - 1, "bottom-right"),
    ];
    let empty: Vec<&str> = corner_cells
        .iter()
        .filter(|(c, _)| !cells[*c])
        .map(|(_, n)| *n)
        .collect();
    if coverage < 0.75 {
        warnings.push(format!(
            "the corners cover only {:.0} % of the image: take views with the sheet reaching every edge of the picture, or the distortion is extrapolated there",
            100.0 * coverage
        ));
    }
    if !empty.is_empty() {
        warnings.push(format!(
            "no corner seen in the {} corner(s) of the image: take views that reach them",
            empty.join(", ")
        ));
    }
    if tilted < 6 {
        warnings.push(format!(
            "only {tilted} views are tilted more than {FRONTAL_DEG} degrees: 8 or more, tilted toward different sides, make the focal length sure"
        ));
    }
    for f in fits {
        if f.rms_px > 3.0 * rms_px.max(0.1) {
            warnings.push(format!(
                "{} fits poorly ({:.2} px RMS against {:.2} px overall): it may be blurred or the sheet bent; consider leaving it out",
                f.name, f.rms_px, rms_px
            ));
        }
    }
    warnings
}
