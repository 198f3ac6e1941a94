//! Camera calibration from views of a flat tag sheet: detections and a sheet layout in; the
//! camera's intrinsics, distortion and their uncertainties out.
//!
//! The method is Zhang's (2000): each view's sheet-to-image homography gives two linear
//! constraints on the image of the absolute conic, which yields the intrinsics; each view's
//! pose follows from its homography. Levenberg-Marquardt then refines fx, fy, cx, cy,
//! k1, k2, p1, p2 (and k3 when the views show its effect) together with every view's pose on
//! the reprojection error of all corners (OpenCV's five-coefficient model). Outlying corners
//! are dropped once, and the covariance of the final fit gives each parameter's standard error.
//!
//! Degenerate input is refused rather than answered wrongly: fewer than [`MIN_VIEWS`] usable
//! views, views that all face the sheet square on (the focal length is then unobservable),
//! a focal length the views do not pin down, or tags whose printed size does not match their
//! spacing on the layout (a resized print or the wrong layout).
//!
//! The stages, in the order a calibration runs them: `layout` (the sheet's JSON), `image`
//! (detect the tags in each picture), `matching` (which sheet tag each detection is),
//! `homography`, `zhang` (first intrinsics and poses), `refine` (Levenberg-Marquardt) and
//! `report` (per-view fits, coverage, warnings); `lens` holds the lens and pose types.

mod homography;
mod image;
mod layout;
mod lens;
mod matching;
mod refine;
mod report;
mod zhang;

pub use homography::homography;
pub use image::{calibrate_images, sheet_detector, sheet_points, GreyImage, MAX_SHEET_TAGS};
pub use layout::{parse_layout, Layout, LayoutError, LayoutTag};
pub use lens::{Lens, SheetPose};
pub use matching::{match_layout, Seen, ViewPoints};

use nalgebra::{Matrix3, Vector3};
use refine::{refine, residual_stats, std_errors, Refined, Work};
use std::fmt;
use trax_model::camera::DEFAULT_FOCAL_PER_WIDTH;
use zhang::{fixed_centre_focal, pose_from_homography, zhang};

/// Views needed for a calibration.
pub const MIN_VIEWS: usize = 4;
/// Tags a view needs to count (its homography and pose need a spread of points).
pub const MIN_TAGS_PER_VIEW: usize = 3;
/// A view whose sheet is within this many degrees of face-on adds nothing to the focal length.
pub const FRONTAL_DEG: f64 = 10.0;
/// Largest accepted relative standard error of fx and fy.
pub const MAX_FOCAL_REL_ERR: f64 = 0.01;
/// Largest accepted deviation of the printed tag size from the layout, relative.
pub const MAX_SCALE_ERR: f64 = 0.02;

/// How one view fits the calibrated camera.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewFit {
    /// Name of the view (the image file).
    pub name: String,
    /// Corners used.
    pub points: usize,
    /// Corners dropped as outliers.
    pub dropped: usize,
    /// RMS reprojection error of its corners, px.
    pub rms_px: f64,
    /// Largest reprojection error, px.
    pub max_px: f64,
    /// The sheet's pose.
    pub pose: SheetPose,
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Image width, px.
    pub width: usize,
    /// Image height, px.
    pub height: usize,
    /// The calibrated lens.
    pub lens: Lens,
    /// Standard errors of fx, fy, cx, cy, k1, k2, p1, p2, k3 (0 for a parameter held fixed).
    pub std_err: [f64; 9],
    /// Whether k3 was estimated (else held at 0).
    pub k3_free: bool,
    /// RMS reprojection error over every corner used, px.
    pub rms_px: f64,
    /// Per-view fits, in input order of the usable views.
    pub views: Vec<ViewFit>,
    /// Views left out and why.
    pub skipped: Vec<(String, String)>,
    /// Fraction of an 8 x 6 grid over the image that holds corners (0..=1).
    pub coverage: f64,
    /// Warnings about weak input (coverage, tilt variety): the result stands but may be
    /// improved by more views.
    pub warnings: Vec<String>,
}

/// Why a calibration was refused; each message says what to do instead.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum CalibError {
    /// Fewer usable views than [`MIN_VIEWS`].
    TooFewViews {
        /// Views that could be used.
        usable: usize,
        /// Views left out and why.
        skipped: Vec<(String, String)>,
    },
    /// Views are of different image sizes.
    MixedSizes {
        /// The first size and a file that has it.
        first: (usize, usize, String),
        /// Another size and a file that has it.
        other: (usize, usize, String),
    },
    /// (Nearly) all views face the sheet square on.
    Frontal {
        /// Views tilted more than [`FRONTAL_DEG`].
        tilted: usize,
        /// Usable views.
        views: usize,
    },
    /// The fit leaves the focal length uncertain (views too alike).
    Weak {
        /// Relative standard error of fx.
        fx_rel: f64,
        /// Relative standard error of fy.
        fy_rel: f64,
    },
    /// The printed tags' size does not match their spacing on the layout.
    WrongScale {
        /// Measured tag side over the layout's, median over all tags.
        ratio: f64,
    },
    /// The optimisation did not reach a plausible camera.
    Diverged(String),
}

impl fmt::Display for CalibError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CalibError::TooFewViews { usable, skipped } => {
                write!(
                    f,
                    "only {usable} usable view(s) of the sheet, at least {MIN_VIEWS} are needed: take more pictures of the whole sheet from different angles"
                )?;
                if !skipped.is_empty() {
                    let names: Vec<String> =
                        skipped.iter().map(|(n, why)| format!("{n} ({why})")).collect();
                    write!(f, "; skipped: {}", names.join(", "))?;
                }
                Ok(())
            }
            CalibError::MixedSizes { first, other } => write!(
                f,
                "images have different sizes: {} is {}x{} but {} is {}x{}: calibrate one camera at one resolution (the one the box runs at)",
                first.2, first.0, first.1, other.2, other.0, other.1
            ),
            CalibError::Frontal { tilted, views } => write!(
                f,
                "{tilted} of {views} views show the sheet tilted more than {FRONTAL_DEG} degrees: face-on views cannot measure the focal length; take views with the sheet tilted 20-50 degrees toward different sides"
            ),
            CalibError::Weak { fx_rel, fy_rel } => write!(
                f,
                "the views leave the focal length uncertain (fx +-{:.1} %, fy +-{:.1} %): add views with the sheet tilted 20-50 degrees toward different sides and covering the image corners",
                100.0 * fx_rel,
                100.0 * fy_rel
            ),
            CalibError::WrongScale { ratio } => write!(
                f,
                "the tags measure {:.1} % of their size on the layout, relative to their spacing: the sheet was resized when printed or belongs to another layout; print `traxbox tags calibration-sheet` at 100 % (actual size) or pass its layout with --sheet",
                100.0 * ratio
            ),
            CalibError::Diverged(why) => write!(
                f,
                "the calibration did not converge ({why}): check that the images show the printed calibration sheet, flat, and in focus"
            ),
        }
    }
}

impl std::error::Error for CalibError {}

/// Calibrates a `width` x `height` camera from `views`; `skipped` lists views the caller
/// already left out (named in the result and in errors).
pub fn calibrate(
    views: &[ViewPoints],
    width: usize,
    height: usize,
    mut skipped: Vec<(String, String)>,
) -> Result<Calibration, CalibError> {
    // Step 1. Keep the views with enough identified tags.
    let usable = usable_views(views, &mut skipped);
    if usable.len() < MIN_VIEWS {
        return Err(CalibError::TooFewViews {
            usable: usable.len(),
            skipped,
        });
    }
    let (w, h) = (width as f64, height as f64);
    // Step 2. Each view's sheet-to-image homography.
    let homs = view_homographies(&usable)?;
    // Step 3. Refuse views that all face the sheet: they cannot measure the focal length.
    let tilted = tilted_views(&homs, w, h);
    if tilted < 3 {
        return Err(CalibError::Frontal {
            tilted,
            views: usable.len(),
        });
    }
    // Step 4. Zhang's closed form: first intrinsics, then each view's pose.
    let init = zhang(&homs, w, h).unwrap_or_else(|| fixed_centre_focal(&homs, w, h));
    let mut work: Vec<Work> = Vec::with_capacity(usable.len());
    for (v, hm) in usable.iter().zip(&homs) {
        let pose = pose_from_homography(hm, &init).ok_or_else(|| {
            CalibError::Diverged(format!("{}: no pose from its homography", v.name))
        })?;
        work.push(Work {
            pts: v.points.clone(),
            active: vec![true; v.points.len()],
            pose,
        });
    }
    // Step 5. Levenberg-Marquardt, staged, outliers dropped once, k3 if the views show it.
    let Refined {
        k,
        work,
        free,
        k3_free,
    } = refine(&init, work);
    // Step 6. Refuse a result that is no camera of this image, or a resized print.
    let lens = Lens::from_array(&k);
    if !(lens.fx > 0.1 * w && lens.fx < 20.0 * w && lens.fy > 0.1 * w && lens.fy < 20.0 * w)
        || !(lens.cx > 0.0 && lens.cx < w && lens.cy > 0.0 && lens.cy < h)
    {
        return Err(CalibError::Diverged(format!(
            "fx {:.1} fy {:.1} cx {:.1} cy {:.1} px are not a camera of a {width}x{height} image",
            lens.fx, lens.fy, lens.cx, lens.cy
        )));
    }
    // A resized print shows first as tags too small or large for their spacing.
    let ratio = scale_ratio(&lens, &work);
    if (ratio - 1.0).abs() > MAX_SCALE_ERR {
        return Err(CalibError::WrongScale { ratio });
    }
    // Step 7. Standard errors: refuse a focal length the views do not pin down.
    let std_err = std_errors(&k, &work, &free);
    let (fx_rel, fy_rel) = (std_err[0] / lens.fx, std_err[1] / lens.fy);
    if !(fx_rel <= MAX_FOCAL_REL_ERR && fy_rel <= MAX_FOCAL_REL_ERR) {
        return Err(CalibError::Weak {
            fx_rel: if fx_rel.is_finite() { fx_rel } else { 1.0 },
            fy_rel: if fy_rel.is_finite() { fy_rel } else { 1.0 },
        });
    }
    // Step 8. The report: per-view fits, coverage, warnings.
    let (sse, n) = residual_stats(&k, &work);
    let rms_px = (sse / n.max(1) as f64).sqrt();
    let names: Vec<&str> = usable.iter().map(|v| v.name.as_str()).collect();
    let (fits, cells) = report::view_fits(&names, &work, &lens, w, h);
    let coverage = report::coverage(&cells);
    let warnings = report::warnings(&cells, tilted, &fits, rms_px);
    Ok(Calibration {
        width,
        height,
        lens,
        std_err,
        k3_free,
        rms_px,
        views: fits,
        skipped,
        coverage,
        warnings,
    })
}

/// The views with at least [`MIN_TAGS_PER_VIEW`] identified tags; the others go to
/// `skipped` with the reason.
fn usable_views<'a>(
    views: &'a [ViewPoints],
    skipped: &mut Vec<(String, String)>,
) -> Vec<&'a ViewPoints> {
    let mut usable: Vec<&ViewPoints> = Vec::new();
    for v in views {
        if v.tags.len() < MIN_TAGS_PER_VIEW {
            skipped.push((
                v.name.clone(),
                format!(
                    "{} tag(s) of the sheet identified, {MIN_TAGS_PER_VIEW} needed",
                    v.tags.len()
                ),
            ));
        } else {
            usable.push(v);
        }
    }
    usable
}

/// Each view's sheet-to-image homography; an error names a view whose corners fit no plane.
fn view_homographies(views: &[&ViewPoints]) -> Result<Vec<Matrix3<f64>>, CalibError> {
    let mut homs = Vec::with_capacity(views.len());
    for v in views {
        let src: Vec<[f64; 2]> = v.points.iter().map(|p| p.0).collect();
        let dst: Vec<[f64; 2]> = v.points.iter().map(|p| p.1).collect();
        match homography(&src, &dst) {
            Some(hm) => homs.push(hm),
            None => {
                return Err(CalibError::Diverged(format!(
                    "{}: its corners do not fit a plane",
                    v.name
                )))
            }
        }
    }
    Ok(homs)
}

/// Views whose sheet is tilted more than [`FRONTAL_DEG`], judged through a nominal webcam
/// lens: the tilt from a homography depends little on the focal length.
fn tilted_views(homs: &[Matrix3<f64>], w: f64, h: f64) -> usize {
    let nominal = Lens {
        fx: DEFAULT_FOCAL_PER_WIDTH * w,
        fy: DEFAULT_FOCAL_PER_WIDTH * w,
        cx: (w - 1.0) / 2.0,
        cy: (h - 1.0) / 2.0,
        dist: [0.0; 5],
    };
    homs.iter()
        .filter_map(|hm| pose_from_homography(hm, &nominal))
        .filter(|p| p.tilt_deg() > FRONTAL_DEG)
        .count()
}

/// Median of the tags' measured side over their layout side, each corner cast back onto the
/// sheet plane through the calibrated lens and the view's pose.
fn scale_ratio(lens: &Lens, work: &[Work]) -> f64 {
    let mut ratios = Vec::new();
    for wv in work {
        let r = wv.pose.rotation();
        let t = Vector3::from(wv.pose.t);
        // The sheet plane in the camera frame: normal n = r * z, n . X = n . t.
        let n = r.column(2).into_owned();
        let d = n.dot(&t);
        let on_sheet = |px: [f64; 2]| -> Option<[f64; 2]> {
            let u = lens.undistort(px);
            let ray = Vector3::new(u[0], u[1], 1.0);
            let den = n.dot(&ray);
            if den.abs() < 1e-9 {
                return None;
            }
            let x = ray * (d / den) - t;
            let s = r.transpose() * x;
            Some([s.x, s.y])
        };
        for (quad, act) in wv.pts.chunks(4).zip(wv.active.chunks(4)) {
            if quad.len() < 4 || act.iter().any(|a| !a) {
                continue;
            }
            let m: Option<Vec<[f64; 2]>> = quad.iter().map(|p| on_sheet(p.1)).collect();
            let Some(m) = m else { continue };
            let meas: f64 = (0..4)
                .map(|k| (m[k][0] - m[(k + 1) % 4][0]).hypot(m[k][1] - m[(k + 1) % 4][1]))
                .sum();
            let lay: f64 = (0..4)
                .map(|k| {
                    (quad[k].0[0] - quad[(k + 1) % 4].0[0])
                        .hypot(quad[k].0[1] - quad[(k + 1) % 4].0[1])
                })
                .sum();
            if lay > 0.0 {
                ratios.push(meas / lay);
            }
        }
    }
    if ratios.is_empty() {
        return 1.0;
    }
    ratios.sort_by(|a, b| a.total_cmp(b));
    ratios[ratios.len() / 2]
}

#[cfg(all(test, feature = "sim"))]
mod tests {
    use super::*;
    use trax_sim::calibration::{CalibrationSheet, Paper};

    fn synthetic(lens: &Lens, poses: &[SheetPose], layout: &Layout) -> Vec<ViewPoints> {
        poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let r = p.rotation();
                let t = Vector3::from(p.t);
                let mut points = Vec::new();
                let mut tags = Vec::new();
                for (l, tag) in layout.tags.iter().enumerate() {
                    let q = tag
                        .corners_mm
                        .map(|c| lens.project(r * Vector3::new(c[0], c[1], 0.0) + t));
                    if q.iter()
                        .all(|q| (0.0..640.0).contains(&q[0]) && (0.0..480.0).contains(&q[1]))
                    {
                        for (c, q) in tag.corners_mm.iter().zip(q) {
                            points.push((*c, q));
                        }
                        tags.push(l);
                    }
                }
                ViewPoints {
                    name: format!("v{i}"),
                    points,
                    tags,
                }
            })
            .collect()
    }

    fn views_of(n: usize) -> Vec<SheetPose> {
        (0..n)
            .map(|i| {
                let a = i as f64 * 2.4;
                let tilt = 0.35 + 0.1 * (i % 3) as f64;
                SheetPose {
                    rvec: [tilt * a.cos(), tilt * a.sin(), 0.3 * (i as f64 - 3.0) / 3.0],
                    t: [-100.0, -120.0, 330.0 + 10.0 * i as f64],
                }
            })
            .collect()
    }

    #[test]
    fn exact_points_give_the_lens_back() {
        let layout = CalibrationSheet::new(Paper::A4).layout();
        let lens = Lens {
            fx: 540.0,
            fy: 545.0,
            cx: 300.0,
            cy: 250.0,
            dist: [-0.3, 0.1, 0.001, -0.0005, 0.0],
        };
        let views = synthetic(&lens, &views_of(8), &layout);
        let c = calibrate(&views, 640, 480, Vec::new()).expect("calibrates");
        assert!((c.lens.fx - 540.0).abs() < 0.01, "{:?}", c.lens);
        assert!((c.lens.cy - 250.0).abs() < 0.01, "{:?}", c.lens);
        assert!((c.lens.dist[0] + 0.3).abs() < 1e-4, "{:?}", c.lens);
        assert!(c.rms_px < 1e-3, "{}", c.rms_px);
    }

    #[test]
    fn face_on_views_are_refused() {
        let layout = CalibrationSheet::new(Paper::A4).layout();
        let lens = Lens {
            fx: 560.0,
            fy: 560.0,
            cx: 319.5,
            cy: 239.5,
            dist: [0.0; 5],
        };
        let poses: Vec<SheetPose> = (0..6)
            .map(|i| SheetPose {
                rvec: [0.02 * i as f64, 0.0, 0.1 * i as f64],
                t: [-100.0, -150.0, 400.0],
            })
            .collect();
        let e = calibrate(&synthetic(&lens, &poses, &layout), 640, 480, Vec::new())
            .expect_err("face-on views must be refused");
        assert!(
            matches!(
                e,
                CalibError::Frontal {
                    tilted: 0,
                    views: 6
                }
            ),
            "{e}"
        );
    }
}
