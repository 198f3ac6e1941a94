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

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};
use std::fmt;
use trax_tracker::camera::CameraModel;
use trax_tracker::detector::Detector;
use trax_tracker::params::{Limits, Params};
use trax_tracker::view::GrayView;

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

/// One tag of a sheet layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutTag {
    /// Dictionary ID.
    pub id: u16,
    /// Corners TL, TR, BR, BL on the sheet plane, mm.
    pub corners_mm: [[f64; 2]; 4],
}

impl LayoutTag {
    fn center(&self) -> [f64; 2] {
        let c = &self.corners_mm;
        [
            (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4.0,
            (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4.0,
        ]
    }
}

/// Where the tags of a calibration sheet are.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Nominal side of the tags, mm.
    pub tag_mm: f64,
    /// Every tag.
    pub tags: Vec<LayoutTag>,
}

/// Why a sheet layout file cannot be used; each message names the file and what it must hold.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    /// The text is not JSON.
    #[error("{file}: not a sheet layout (JSON: {error}); write one with `traxbox tags calibration-sheet --json`")]
    NotJson {
        /// The file's name as given.
        file: String,
        /// What the parser said.
        error: serde_json::Error,
    },
    /// The layout is of another tag family.
    #[error(
        "{file}: family {family:?} is not {:?}: the tracker only reads {} tags",
        trax_tracker::FAMILY,
        trax_tracker::FAMILY
    )]
    Family {
        /// The file's name as given.
        file: String,
        /// The family it names.
        family: String,
    },
    /// `tag_mm` is missing or not a positive number.
    #[error("{file}: \"tag_mm\" must be a positive number of mm")]
    TagSize {
        /// The file's name as given.
        file: String,
    },
    /// `tags` is missing or not a list.
    #[error("{file}: \"tags\" must be a list of {{\"id\", \"corners_mm\"}}")]
    NoTags {
        /// The file's name as given.
        file: String,
    },
    /// A tag's `id` is missing or not in the dictionary.
    #[error("{file}: tags[{index}].id must be a tag ID 0..={}", trax_tracker::DICTIONARY_LEN - 1)]
    TagId {
        /// The file's name as given.
        file: String,
        /// The tag's place in the list.
        index: usize,
    },
    /// A tag's `corners_mm` is not four finite `[x, y]` pairs.
    #[error("{file}: tags[{index}].corners_mm must be four [x, y] pairs in mm (TL, TR, BR, BL)")]
    Corners {
        /// The file's name as given.
        file: String,
        /// The tag's place in the list.
        index: usize,
    },
    /// Fewer than 4 tags: too few for a homography per view.
    #[error("{file}: a calibration sheet needs at least 4 tags, the layout has {found}")]
    TooFewTags {
        /// The file's name as given.
        file: String,
        /// Tags in the layout.
        found: usize,
    },
}

impl Layout {
    /// The layout of a sheet printed by `traxbox tags calibration-sheet`.
    pub fn from_sheet(sheet: &trax_sim::calibration::CalibrationSheet) -> Layout {
        Layout {
            tag_mm: sheet.tag_mm,
            tags: sheet
                .tags
                .iter()
                .map(|t| LayoutTag {
                    id: t.id,
                    corners_mm: t.corners_mm(sheet.tag_mm),
                })
                .collect(),
        }
    }

    /// Parses `{"family", "tag_mm", "tags": [{"id", "corners_mm"}]}`; `file` names the source
    /// in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Layout, LayoutError> {
        let file = || file.to_string();
        let v: serde_json::Value =
            serde_json::from_str(text).map_err(|error| LayoutError::NotJson {
                file: file(),
                error,
            })?;
        if let Some(f) = v.get("family").and_then(|f| f.as_str()) {
            if f != trax_tracker::FAMILY {
                return Err(LayoutError::Family {
                    file: file(),
                    family: f.to_string(),
                });
            }
        }
        let tag_mm = v
            .get("tag_mm")
            .and_then(|t| t.as_f64())
            .filter(|t| t.is_finite() && *t > 0.0)
            .ok_or_else(|| LayoutError::TagSize { file: file() })?;
        let list = v
            .get("tags")
            .and_then(|t| t.as_array())
            .ok_or_else(|| LayoutError::NoTags { file: file() })?;
        let mut tags = Vec::with_capacity(list.len());
        for (k, t) in list.iter().enumerate() {
            let id = t
                .get("id")
                .and_then(|i| i.as_u64())
                .filter(|&i| (i as usize) < trax_tracker::DICTIONARY_LEN)
                .ok_or_else(|| LayoutError::TagId {
                    file: file(),
                    index: k,
                })?;
            let corners: Option<Vec<[f64; 2]>> = t
                .get("corners_mm")
                .and_then(|c| c.as_array())
                .filter(|c| c.len() == 4)
                .map(|c| {
                    c.iter()
                        .map(|p| {
                            let p = p.as_array()?;
                            let x = p.first()?.as_f64()?;
                            let y = p.get(1)?.as_f64()?;
                            (p.len() == 2 && x.is_finite() && y.is_finite()).then_some([x, y])
                        })
                        .collect()
                })
                .unwrap_or(None);
            let c = corners.ok_or_else(|| LayoutError::Corners {
                file: file(),
                index: k,
            })?;
            tags.push(LayoutTag {
                id: id as u16,
                corners_mm: [c[0], c[1], c[2], c[3]],
            });
        }
        if tags.len() < 4 {
            return Err(LayoutError::TooFewTags {
                file: file(),
                found: tags.len(),
            });
        }
        Ok(Layout { tag_mm, tags })
    }
}

/// One detected tag: ID and image corners TL, TR, BR, BL (distorted pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seen {
    /// Dictionary ID.
    pub id: u16,
    /// Corners in pixels.
    pub corners: [[f64; 2]; 4],
}

/// Homography (3x3) from four or more point pairs by the normalised DLT; `None` when the
/// points are degenerate.
pub fn homography(src: &[[f64; 2]], dst: &[[f64; 2]]) -> Option<Matrix3<f64>> {
    if src.len() < 4 || src.len() != dst.len() {
        return None;
    }
    let norm = |pts: &[[f64; 2]]| -> Matrix3<f64> {
        let n = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |a, p| (a.0 + p[0] / n, a.1 + p[1] / n));
        let d = pts
            .iter()
            .map(|p| ((p[0] - mx).powi(2) + (p[1] - my).powi(2)).sqrt())
            .sum::<f64>()
            / n;
        let s = if d > 1e-12 { 2f64.sqrt() / d } else { 1.0 };
        Matrix3::new(s, 0.0, -s * mx, 0.0, s, -s * my, 0.0, 0.0, 1.0)
    };
    let (ts, td) = (norm(src), norm(dst));
    let mut a = DMatrix::<f64>::zeros(2 * src.len().max(5), 9);
    for (i, (s, d)) in src.iter().zip(dst).enumerate() {
        let p = ts * Vector3::new(s[0], s[1], 1.0);
        let q = td * Vector3::new(d[0], d[1], 1.0);
        let (x, y) = (p.x / p.z, p.y / p.z);
        let (u, v) = (q.x / q.z, q.y / q.z);
        let r0 = [-x, -y, -1.0, 0.0, 0.0, 0.0, u * x, u * y, u];
        let r1 = [0.0, 0.0, 0.0, -x, -y, -1.0, v * x, v * y, v];
        for j in 0..9 {
            a[(2 * i, j)] = r0[j];
            a[(2 * i + 1, j)] = r1[j];
        }
    }
    let svd = a.svd(false, true);
    let vt = svd.v_t?;
    let (k, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let h = vt.row(k);
    let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
    let out = td.try_inverse()? * hn * ts;
    let scale = out.norm();
    (scale.is_finite() && scale > 0.0).then(|| out / scale)
}

fn apply(h: &Matrix3<f64>, p: [f64; 2]) -> Option<[f64; 2]> {
    let q = h * Vector3::new(p[0], p[1], 1.0);
    (q.z.abs() > 1e-12).then(|| [q.x / q.z, q.y / q.z])
}

const UNIT_SQUARE: [[f64; 2]; 4] = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];

/// Which layout tag each detection is: `result[i]` is the layout index of `seen[i]`, or
/// `None` when it cannot be told. A tag is placed by its neighbours in the image (within
/// about two tag sides): the ID and relative position of any one neighbour pick its place
/// among the layout tags of its ID, so any part of the sheet with two neighbouring tags is
/// enough. Two detections claiming one place are both dropped.
pub fn match_layout(layout: &Layout, seen: &[Seen]) -> Vec<Option<usize>> {
    // Image -> tag frame (half sides, y toward the slot) of every detection.
    let frames: Vec<Option<(Matrix3<f64>, [f64; 2])>> = seen
        .iter()
        .map(|s| {
            let h = homography(&UNIT_SQUARE, &s.corners)?;
            let c = apply(&h, [0.0, 0.0])?;
            Some((h.try_inverse()?, c))
        })
        .collect();
    let centres: Vec<[f64; 2]> = layout.tags.iter().map(|t| t.center()).collect();
    let mut out = vec![None; seen.len()];
    for (i, s) in seen.iter().enumerate() {
        let Some((inv, _)) = &frames[i] else { continue };
        let mut votes: Vec<(usize, usize)> = Vec::new();
        for (j, e) in seen.iter().enumerate() {
            let Some((_, ce)) = frames[j] else { continue };
            if i == j {
                continue;
            }
            let Some([a, b]) = apply(inv, ce) else {
                continue;
            };
            if a * a + b * b > 25.0 {
                continue;
            }
            for (l, lt) in layout.tags.iter().enumerate() {
                if lt.id != s.id {
                    continue;
                }
                let c = &lt.corners_mm;
                let ex = [(c[1][0] - c[0][0]) / 2.0, (c[1][1] - c[0][1]) / 2.0];
                let ey = [(c[0][0] - c[3][0]) / 2.0, (c[0][1] - c[3][1]) / 2.0];
                let side = 2.0 * (ex[0].hypot(ex[1]) + ey[0].hypot(ey[1])) / 2.0;
                let p = [
                    centres[l][0] + a * ex[0] + b * ey[0],
                    centres[l][1] + a * ex[1] + b * ey[1],
                ];
                let hit = layout.tags.iter().zip(&centres).any(|(m, cm)| {
                    m.id == e.id && (cm[0] - p[0]).hypot(cm[1] - p[1]) < 0.35 * side
                });
                if hit {
                    match votes.iter_mut().find(|v| v.0 == l) {
                        Some(v) => v.1 += 1,
                        None => votes.push((l, 1)),
                    }
                }
            }
        }
        votes.sort_by_key(|v| std::cmp::Reverse(v.1));
        match votes.as_slice() {
            [(l, _)] => out[i] = Some(*l),
            [(l, n1), (_, n2), ..] if n1 > n2 => out[i] = Some(*l),
            _ => {}
        }
    }
    for i in 0..out.len() {
        if let Some(l) = out[i] {
            let dup: Vec<usize> = (0..out.len()).filter(|&k| out[k] == Some(l)).collect();
            if dup.len() > 1 {
                for k in dup {
                    out[k] = None;
                }
            }
        }
    }
    out
}

/// The corners of one view matched to the sheet: `(sheet mm, image pixel)` pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewPoints {
    /// Name shown in reports (the image file).
    pub name: String,
    /// Sheet-plane point (mm) and its pixel, four per matched tag.
    pub points: Vec<([f64; 2], [f64; 2])>,
    /// Layout tag index of each group of four points.
    pub tags: Vec<usize>,
}

impl ViewPoints {
    /// Matches `seen` against `layout` and keeps the identified tags' corners.
    pub fn new(name: &str, layout: &Layout, seen: &[Seen]) -> ViewPoints {
        let m = match_layout(layout, seen);
        let mut points = Vec::new();
        let mut tags = Vec::new();
        for (s, l) in seen.iter().zip(m) {
            if let Some(l) = l {
                for k in 0..4 {
                    points.push((layout.tags[l].corners_mm[k], s.corners[k]));
                }
                tags.push(l);
            }
        }
        ViewPoints {
            name: name.to_string(),
            points,
            tags,
        }
    }
}

/// Intrinsics and distortion in the OpenCV layout.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    /// Focal length along x, px.
    pub fx: f64,
    /// Focal length along y, px.
    pub fy: f64,
    /// Principal point x, px.
    pub cx: f64,
    /// Principal point y, px.
    pub cy: f64,
    /// `[k1, k2, p1, p2, k3]`.
    pub dist: [f64; 5],
}

impl Lens {
    fn to_array(self) -> [f64; 9] {
        let d = self.dist;
        [
            self.fx, self.fy, self.cx, self.cy, d[0], d[1], d[2], d[3], d[4],
        ]
    }

    fn from_array(a: &[f64]) -> Lens {
        Lens {
            fx: a[0],
            fy: a[1],
            cx: a[2],
            cy: a[3],
            dist: [a[4], a[5], a[6], a[7], a[8]],
        }
    }

    /// The shared lens model (`trax_model`) with these values.
    pub fn model(&self) -> trax_model::CameraModel<f64> {
        trax_model::CameraModel {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            dist: self.dist,
        }
    }

    /// Pixel of camera-frame point `p` (distortion applied); points at or behind the camera
    /// are pushed just in front of it so the result stays finite.
    pub fn project(&self, p: Vector3<f64>) -> [f64; 2] {
        let z = p.z.max(1e-9);
        self.model().normalised_to_pixel([p.x / z, p.y / z])
    }

    /// The normalised ray `(x, y)` (z = 1) seen at `pixel`, by Newton's method.
    pub fn undistort(&self, pixel: [f64; 2]) -> [f64; 2] {
        self.model().undistort(pixel)
    }
}

/// Pose of the sheet in one view: rotation vector (axis times angle, rad) and translation (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SheetPose {
    /// Rotation from the sheet frame to the camera frame as a rotation vector.
    pub rvec: [f64; 3],
    /// Sheet origin in the camera frame, mm.
    pub t: [f64; 3],
}

impl SheetPose {
    fn rotation(&self) -> Matrix3<f64> {
        Rotation3::new(Vector3::from(self.rvec)).into_inner()
    }

    /// Angle between the sheet's normal and the optical axis, degrees (0 = face-on).
    pub fn tilt_deg(&self) -> f64 {
        let r = self.rotation();
        r[(2, 2)].abs().clamp(0.0, 1.0).acos().to_degrees()
    }
}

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

/// A view with its homography and current pose during the fit.
struct Work {
    pts: Vec<([f64; 2], [f64; 2])>,
    active: Vec<bool>,
    pose: SheetPose,
}

/// Calibrates a `width` x `height` camera from `views`; `skipped` lists views the caller
/// already left out (named in the result and in errors).
pub fn calibrate(
    views: &[ViewPoints],
    width: usize,
    height: usize,
    mut skipped: Vec<(String, String)>,
) -> Result<Calibration, CalibError> {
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
    if usable.len() < MIN_VIEWS {
        return Err(CalibError::TooFewViews {
            usable: usable.len(),
            skipped,
        });
    }
    let (w, h) = (width as f64, height as f64);
    let mut homs = Vec::with_capacity(usable.len());
    for v in &usable {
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
    // Face-on check with a nominal webcam lens: the tilt from a homography depends little on
    // the focal length.
    let nominal = Lens {
        fx: 0.875 * w,
        fy: 0.875 * w,
        cx: (w - 1.0) / 2.0,
        cy: (h - 1.0) / 2.0,
        dist: [0.0; 5],
    };
    let tilted = homs
        .iter()
        .filter_map(|hm| pose_from_homography(hm, &nominal))
        .filter(|p| p.tilt_deg() > FRONTAL_DEG)
        .count();
    if tilted < 3 {
        return Err(CalibError::Frontal {
            tilted,
            views: usable.len(),
        });
    }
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
    let mut k = init.to_array();
    // Stage by stage, so that the distortion starts from a sensible focal length.
    let stages: [&[usize]; 2] = [&[0, 1, 2, 3, 4], &[0, 1, 2, 3, 4, 5, 6, 7]];
    for free in stages {
        lm(&mut k, &mut work, free, 60);
    }
    // Drop outlying corners (a misread corner or a wrong match) once, then refit.
    let (sse0, n0) = residual_stats(&k, &work);
    let rms0 = (sse0 / n0.max(1) as f64).sqrt();
    let limit = (4.0 * rms0).max(1.0);
    for wv in &mut work {
        let r = wv.pose.rotation();
        let t = Vector3::from(wv.pose.t);
        let lens = Lens::from_array(&k);
        for (p, a) in wv.pts.iter().zip(wv.active.iter_mut()) {
            let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
            if (q[0] - p.1[0]).hypot(q[1] - p.1[1]) > limit {
                *a = false;
            }
        }
    }
    let free8: &[usize] = &[0, 1, 2, 3, 4, 5, 6, 7];
    let cost8 = lm(&mut k, &mut work, free8, 100);
    let mut free: Vec<usize> = free8.to_vec();
    // k3 only when the views show it: significant, and a clear gain in the fit.
    let mut k_try = k;
    let mut work_try: Vec<Work> = work
        .iter()
        .map(|wv| Work {
            pts: wv.pts.clone(),
            active: wv.active.clone(),
            pose: wv.pose,
        })
        .collect();
    let free9: &[usize] = &[0, 1, 2, 3, 4, 5, 6, 7, 8];
    let cost9 = lm(&mut k_try, &mut work_try, free9, 100);
    let se9 = std_errors(&k_try, &work_try, free9);
    let k3_free = cost9 < 0.98 * cost8 && k_try[8].abs() > 3.0 * se9[8] && se9[8].is_finite();
    if k3_free {
        k = k_try;
        work = work_try;
        free = free9.to_vec();
    }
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
    let std_err = std_errors(&k, &work, &free);
    let (fx_rel, fy_rel) = (std_err[0] / lens.fx, std_err[1] / lens.fy);
    if !(fx_rel <= MAX_FOCAL_REL_ERR && fy_rel <= MAX_FOCAL_REL_ERR) {
        return Err(CalibError::Weak {
            fx_rel: if fx_rel.is_finite() { fx_rel } else { 1.0 },
            fy_rel: if fy_rel.is_finite() { fy_rel } else { 1.0 },
        });
    }
    let (sse, n) = residual_stats(&k, &work);
    let rms_px = (sse / n.max(1) as f64).sqrt();
    let mut fits = Vec::with_capacity(work.len());
    let mut cells = [false; 48];
    for (v, wv) in usable.iter().zip(&work) {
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
            let gx = ((p.1[0] / w * 8.0) as usize).min(7);
            let gy = ((p.1[1] / h * 6.0) as usize).min(5);
            cells[gy * 8 + gx] = true;
        }
        fits.push(ViewFit {
            name: v.name.clone(),
            points: m,
            dropped: wv.active.iter().filter(|a| !**a).count(),
            rms_px: (s / m.max(1) as f64).sqrt(),
            max_px: mx,
            pose: wv.pose,
        });
    }
    let coverage = cells.iter().filter(|c| **c).count() as f64 / 48.0;
    let mut warnings = Vec::new();
    let corner_cells = [
        (0, "top-left"),
        (7, "top-right"),
        (40, "bottom-left"),
        (47, "bottom-right"),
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
    for f in &fits {
        if f.rms_px > 3.0 * rms_px.max(0.1) {
            warnings.push(format!(
                "{} fits poorly ({:.2} px RMS against {:.2} px overall): it may be blurred or the sheet bent; consider leaving it out",
                f.name, f.rms_px, rms_px
            ));
        }
    }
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

/// Zhang's closed form from the homographies (pixel coordinates normalised for
/// conditioning); `None` when the result is not a plausible camera.
fn zhang(homs: &[Matrix3<f64>], w: f64, h: f64) -> Option<Lens> {
    let s = w.max(h);
    let nrm = Matrix3::new(
        1.0 / s,
        0.0,
        -w / 2.0 / s,
        0.0,
        1.0 / s,
        -h / 2.0 / s,
        0.0,
        0.0,
        1.0,
    );
    let mut v = DMatrix::<f64>::zeros(2 * homs.len().max(3), 6);
    for (k, hm) in homs.iter().enumerate() {
        let hn = nrm * hm;
        let hn = hn / hn.norm();
        let vij = |i: usize, j: usize| -> [f64; 6] {
            let (a, b) = (hn.column(i), hn.column(j));
            [
                a[0] * b[0],
                a[0] * b[1] + a[1] * b[0],
                a[1] * b[1],
                a[2] * b[0] + a[0] * b[2],
                a[2] * b[1] + a[1] * b[2],
                a[2] * b[2],
            ]
        };
        let v12 = vij(0, 1);
        let v11 = vij(0, 0);
        let v22 = vij(1, 1);
        for c in 0..6 {
            v[(2 * k, c)] = v12[c];
            v[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    let svd = v.svd(false, true);
    let vt = svd.v_t?;
    let (kmin, _) = svd
        .singular_values
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))?;
    let b = vt.row(kmin);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let alpha = alpha2.sqrt();
    let beta = beta2.sqrt();
    let gamma = -b12 * alpha2 * beta / lambda;
    let u0 = gamma * v0 / beta - b13 * alpha2 / lambda;
    let lens = Lens {
        fx: alpha * s,
        fy: beta * s,
        cx: u0 * s + w / 2.0,
        cy: v0 * s + h / 2.0,
        dist: [0.0; 5],
    };
    let plausible = lens.fx > 0.2 * w
        && lens.fx < 10.0 * w
        && (lens.fy / lens.fx - 1.0).abs() < 0.2
        && (lens.cx - w / 2.0).abs() < 0.25 * w
        && (lens.cy - h / 2.0).abs() < 0.25 * h;
    plausible.then_some(lens)
}

/// The focal length (square pixels) with the principal point at the image centre, from
/// the same two constraints per view: the fallback when Zhang's closed form fails.
fn fixed_centre_focal(homs: &[Matrix3<f64>], w: f64, h: f64) -> Lens {
    let (cx, cy) = ((w - 1.0) / 2.0, (h - 1.0) / 2.0);
    let t = Matrix3::new(1.0, 0.0, -cx, 0.0, 1.0, -cy, 0.0, 0.0, 1.0);
    let (mut saa, mut sab) = (0.0, 0.0);
    for hm in homs {
        let m = t * hm;
        let m = m / m.norm();
        let c = |i: usize, j: usize| m[(i, j)];
        // x = 1 / f^2: a x + b = 0 for each constraint.
        let rows = [
            (c(0, 0) * c(0, 1) + c(1, 0) * c(1, 1), c(2, 0) * c(2, 1)),
            (
                c(0, 0).powi(2) + c(1, 0).powi(2) - c(0, 1).powi(2) - c(1, 1).powi(2),
                c(2, 0).powi(2) - c(2, 1).powi(2),
            ),
        ];
        for (a, b) in rows {
            saa += a * a;
            sab += a * b;
        }
    }
    let x = -sab / saa;
    let f = if x.is_finite() && x > 0.0 {
        1.0 / x.sqrt()
    } else {
        0.875 * w
    };
    Lens {
        fx: f,
        fy: f,
        cx,
        cy,
        dist: [0.0; 5],
    }
}

/// The sheet's pose from a homography and intrinsics (Zhang, section 3.1), rotation made
/// orthonormal; `None` for a degenerate homography.
fn pose_from_homography(hm: &Matrix3<f64>, lens: &Lens) -> Option<SheetPose> {
    let kinv = Matrix3::new(
        1.0 / lens.fx,
        0.0,
        -lens.cx / lens.fx,
        0.0,
        1.0 / lens.fy,
        -lens.cy / lens.fy,
        0.0,
        0.0,
        1.0,
    );
    let m = kinv * hm;
    let (h1, h2, h3) = (m.column(0), m.column(1), m.column(2));
    let mut lambda = 1.0 / h1.norm();
    if !lambda.is_finite() {
        return None;
    }
    if h3[2] * lambda < 0.0 {
        lambda = -lambda;
    }
    let r1 = h1 * lambda;
    let r2 = h2 * lambda;
    let r3 = r1.cross(&r2);
    let t = h3 * lambda;
    let q = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = q.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut r = u * vt;
    if r.determinant() < 0.0 {
        r = -r;
    }
    let rot = Rotation3::from_matrix_unchecked(r);
    let rv = rot.scaled_axis();
    Some(SheetPose {
        rvec: [rv.x, rv.y, rv.z],
        t: [t.x, t.y, t.z],
    })
}

/// Sum of squared residuals and the number of corners used.
fn residual_stats(k: &[f64; 9], work: &[Work]) -> (f64, usize) {
    let lens = Lens::from_array(k);
    let (mut s, mut n) = (0.0, 0);
    for wv in work {
        let r = wv.pose.rotation();
        let t = Vector3::from(wv.pose.t);
        for (p, &a) in wv.pts.iter().zip(&wv.active) {
            if a {
                let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
                s += (q[0] - p.1[0]).powi(2) + (q[1] - p.1[1]).powi(2);
                n += 1;
            }
        }
    }
    (s, n)
}

/// Residuals (projected minus observed) and Jacobians of one view: with respect to the 9 lens
/// parameters and to its 6 pose parameters, by central differences.
fn view_jacobian(k: &[f64; 9], wv: &Work) -> (Vec<f64>, Vec<[f64; 9]>, Vec<[f64; 6]>) {
    let pts: Vec<&([f64; 2], [f64; 2])> = wv
        .pts
        .iter()
        .zip(&wv.active)
        .filter(|(_, a)| **a)
        .map(|(p, _)| p)
        .collect();
    let project_all = |k: &[f64; 9], pose: &SheetPose| -> Vec<f64> {
        let lens = Lens::from_array(k);
        let r = pose.rotation();
        let t = Vector3::from(pose.t);
        let mut out = Vec::with_capacity(2 * pts.len());
        for p in &pts {
            let q = lens.project(r * Vector3::new(p.0[0], p.0[1], 0.0) + t);
            out.push(q[0]);
            out.push(q[1]);
        }
        out
    };
    let base = project_all(k, &wv.pose);
    let m = base.len();
    let mut res = Vec::with_capacity(m);
    for (i, p) in pts.iter().enumerate() {
        res.push(base[2 * i] - p.1[0]);
        res.push(base[2 * i + 1] - p.1[1]);
    }
    let mut jk = vec![[0.0; 9]; m];
    for j in 0..9 {
        let hstep = if j < 4 {
            1e-4 * k[j].abs().max(1.0)
        } else {
            1e-6
        };
        let (mut kp, mut km) = (*k, *k);
        kp[j] += hstep;
        km[j] -= hstep;
        let (a, b) = (project_all(&kp, &wv.pose), project_all(&km, &wv.pose));
        for (row, (a, b)) in jk.iter_mut().zip(a.iter().zip(&b)) {
            row[j] = (a - b) / (2.0 * hstep);
        }
    }
    let mut jp = vec![[0.0; 6]; m];
    for j in 0..6 {
        let hstep = if j < 3 {
            1e-6
        } else {
            1e-5 * wv.pose.t[j - 3].abs().max(1.0)
        };
        let (mut pp, mut pm) = (wv.pose, wv.pose);
        if j < 3 {
            pp.rvec[j] += hstep;
            pm.rvec[j] -= hstep;
        } else {
            pp.t[j - 3] += hstep;
            pm.t[j - 3] -= hstep;
        }
        let (a, b) = (project_all(k, &pp), project_all(k, &pm));
        for (row, (a, b)) in jp.iter_mut().zip(a.iter().zip(&b)) {
            row[j] = (a - b) / (2.0 * hstep);
        }
    }
    (res, jk, jp)
}

/// Normal equations `J^T J` and `J^T r` over the lens parameters in `free` and every pose.
fn normal_equations(
    k: &[f64; 9],
    work: &[Work],
    free: &[usize],
) -> (DMatrix<f64>, DVector<f64>, f64) {
    let nf = free.len();
    let n = nf + 6 * work.len();
    let mut a = DMatrix::<f64>::zeros(n, n);
    let mut g = DVector::<f64>::zeros(n);
    let mut cost = 0.0;
    for (v, wv) in work.iter().enumerate() {
        let (res, jk, jp) = view_jacobian(k, wv);
        let o = nf + 6 * v;
        for i in 0..res.len() {
            let mut row = [0.0; 15];
            for (c, &f) in free.iter().enumerate() {
                row[c] = jk[i][f];
            }
            row[nf..nf + 6].copy_from_slice(&jp[i]);
            let idx = |c: usize| if c < nf { c } else { o + c - nf };
            for c1 in 0..nf + 6 {
                if row[c1] == 0.0 {
                    continue;
                }
                g[idx(c1)] += row[c1] * res[i];
                for c2 in 0..nf + 6 {
                    a[(idx(c1), idx(c2))] += row[c1] * row[c2];
                }
            }
            cost += res[i] * res[i];
        }
    }
    (a, g, cost)
}

/// Levenberg-Marquardt on the reprojection error over the lens parameters in `free` (the
/// others held) and every view's pose; returns the final sum of squared residuals.
fn lm(k: &mut [f64; 9], work: &mut [Work], free: &[usize], iterations: usize) -> f64 {
    let nf = free.len();
    let mut lambda = 1e-3;
    let (mut a, mut g, mut cost) = normal_equations(k, work, free);
    for _ in 0..iterations {
        let mut aug = a.clone();
        for i in 0..aug.nrows() {
            aug[(i, i)] += lambda * a[(i, i)].max(1e-9);
        }
        let Some(ch) = aug.cholesky() else {
            lambda *= 10.0;
            continue;
        };
        let delta = ch.solve(&(-&g));
        let mut k_new = *k;
        for (c, &f) in free.iter().enumerate() {
            k_new[f] += delta[c];
        }
        let poses: Vec<SheetPose> = work
            .iter()
            .enumerate()
            .map(|(v, wv)| {
                let o = nf + 6 * v;
                SheetPose {
                    rvec: [
                        wv.pose.rvec[0] + delta[o],
                        wv.pose.rvec[1] + delta[o + 1],
                        wv.pose.rvec[2] + delta[o + 2],
                    ],
                    t: [
                        wv.pose.t[0] + delta[o + 3],
                        wv.pose.t[1] + delta[o + 4],
                        wv.pose.t[2] + delta[o + 5],
                    ],
                }
            })
            .collect();
        let old: Vec<SheetPose> = work.iter().map(|wv| wv.pose).collect();
        for (wv, p) in work.iter_mut().zip(&poses) {
            wv.pose = *p;
        }
        let (new_cost, _) = residual_stats(&k_new, work);
        if new_cost.is_finite() && new_cost < cost {
            let gain = (cost - new_cost) / cost.max(1e-30);
            *k = k_new;
            (a, g, cost) = normal_equations(k, work, free);
            lambda = (lambda / 3.0).max(1e-12);
            if gain < 1e-12 {
                break;
            }
        } else {
            for (wv, p) in work.iter_mut().zip(&old) {
                wv.pose = *p;
            }
            lambda *= 4.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    cost
}

/// Standard errors of the 9 lens parameters (0 for those not in `free`) from the fit's
/// covariance `s^2 (J^T J)^-1`, s^2 the residual variance.
fn std_errors(k: &[f64; 9], work: &[Work], free: &[usize]) -> [f64; 9] {
    let (a, _, cost) = normal_equations(k, work, free);
    let (_, n) = residual_stats(k, work);
    let dof = (2 * n).saturating_sub(a.nrows()).max(1);
    let s2 = cost / dof as f64;
    let mut out = [0.0; 9];
    let Some(inv) = a.cholesky().map(|c| c.inverse()) else {
        return [f64::INFINITY; 9];
    };
    for (c, &f) in free.iter().enumerate() {
        out[f] = (s2 * inv[(c, c)]).max(0.0).sqrt();
    }
    out
}

/// One grey image of the sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct GreyImage {
    /// Name shown in reports (the file).
    pub name: String,
    /// Width, px.
    pub width: usize,
    /// Height, px.
    pub height: usize,
    /// Row-major 8-bit luminance, `width * height` bytes.
    pub pixels: Vec<u8>,
}

/// Tags a calibration frame may hold (a whole A3 sheet and then some).
pub const MAX_SHEET_TAGS: usize = 128;

/// A detector for calibration frames of `width` x `height`: default parameters, room for a
/// whole sheet of tags; an error for a frame size the tracker cannot take.
pub fn sheet_detector(
    width: usize,
    height: usize,
) -> Result<Detector<'static>, trax_tracker::StorageError> {
    let limits = Limits {
        max_tags: MAX_SHEET_TAGS,
        ..Limits::default()
    };
    Detector::boxed(width, height, Params::default(), limits)
}

/// The sheet's corners in one image: detected through `lens` (`None`: straight edges in the
/// raw image), matched to `layout`. An image the detector cannot take gives no points.
pub fn sheet_points(
    det: &mut Detector,
    img: &GreyImage,
    layout: &Layout,
    lens: Option<&Lens>,
) -> ViewPoints {
    det.set_lens(lens.map(|l| CameraModel {
        fx: l.fx as f32,
        fy: l.fy as f32,
        cx: l.cx as f32,
        cy: l.cy as f32,
        dist: l.dist.map(|d| d as f32),
    }));
    let seen: Vec<Seen> = match GrayView::grey(&img.pixels, img.width, img.height)
        .ok()
        .and_then(|v| det.detect(&v).ok().map(|d| d.to_vec()))
    {
        Some(d) => d
            .iter()
            .map(|d| Seen {
                id: d.id,
                corners: d.corners.map(|c| [c[0] as f64, c[1] as f64]),
            })
            .collect(),
        None => Vec::new(),
    };
    ViewPoints::new(&img.name, layout, &seen)
}

/// Calibrates from images of the sheet: all of one size; tags detected with straight edges
/// first, then once more through the first estimate of the lens when it bends edges by more
/// than a tenth of a pixel (a wide-angle lens bows a tag's sides), and calibrated again.
pub fn calibrate_images(
    images: &[GreyImage],
    layout: &Layout,
    skipped: Vec<(String, String)>,
) -> Result<Calibration, CalibError> {
    let Some(first) = images.first() else {
        return Err(CalibError::TooFewViews { usable: 0, skipped });
    };
    let (w, h) = (first.width, first.height);
    if let Some(o) = images.iter().find(|i| (i.width, i.height) != (w, h)) {
        return Err(CalibError::MixedSizes {
            first: (w, h, first.name.clone()),
            other: (o.width, o.height, o.name.clone()),
        });
    }
    let mut det = match sheet_detector(w, h) {
        Ok(d) => d,
        // No image of this size can be read: every one is skipped, with the reason.
        Err(e) => {
            let reason = e.to_string();
            let mut skipped = skipped;
            skipped.extend(images.iter().map(|i| (i.name.clone(), reason.clone())));
            return Err(CalibError::TooFewViews { usable: 0, skipped });
        }
    };
    let views: Vec<ViewPoints> = images
        .iter()
        .map(|i| sheet_points(&mut det, i, layout, None))
        .collect();
    let first_fit = calibrate(&views, w, h, skipped.clone())?;
    if max_distortion_px(&first_fit.lens, w, h) < 0.1 {
        return Ok(first_fit);
    }
    let views: Vec<ViewPoints> = images
        .iter()
        .map(|i| sheet_points(&mut det, i, layout, Some(&first_fit.lens)))
        .collect();
    match calibrate(&views, w, h, skipped) {
        Ok(second) => Ok(second),
        Err(_) => Ok(first_fit),
    }
}

/// Largest shift the lens's distortion gives a point of a tag's side relative to the
/// straight line through its ends, estimated as the distortion's displacement change over a
/// 40 px span anywhere on the image, px.
fn max_distortion_px(lens: &Lens, w: usize, h: usize) -> f64 {
    let ideal = Lens {
        dist: [0.0; 5],
        ..*lens
    };
    let mut worst: f64 = 0.0;
    for gy in 0..=6 {
        for gx in 0..=8 {
            let p = [
                gx as f64 * (w as f64 - 1.0) / 8.0,
                gy as f64 * (h as f64 - 1.0) / 6.0,
            ];
            let shift = |p: [f64; 2]| {
                let n = ideal.undistort(p);
                let q = lens.project(Vector3::new(n[0], n[1], 1.0));
                [q[0] - p[0], q[1] - p[1]]
            };
            let a = shift([p[0] - 20.0, p[1]]);
            let b = shift([p[0] + 20.0, p[1]]);
            let m = shift(p);
            let bow = ((m[0] - (a[0] + b[0]) / 2.0).powi(2) + (m[1] - (a[1] + b[1]) / 2.0).powi(2))
                .sqrt();
            worst = worst.max(bow);
        }
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_json_errors_name_file_and_field() {
        let e = Layout::from_json("{", "s.json").unwrap_err();
        assert!(matches!(e, LayoutError::NotJson { .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with("s.json: not a sheet layout (JSON: "),
            "{e}"
        );
        let e = Layout::from_json(r#"{"family": "tag36h11", "tag_mm": 30}"#, "s.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.json: family \"tag36h11\" is not \"trax9\": the tracker only reads trax9 tags"
        );
        let sq = "[[0,0],[30,0],[30,30],[0,30]]";
        let text = format!(
            r#"{{"tag_mm": 30, "tags": [{{"id": 1, "corners_mm": {sq}}}, {{"id": 13, "corners_mm": {sq}}}]}}"#
        );
        let e = Layout::from_json(&text, "s.json").unwrap_err();
        assert!(matches!(e, LayoutError::TagId { index: 1, .. }), "{e:?}");
        assert_eq!(e.to_string(), "s.json: tags[1].id must be a tag ID 0..=12");
        let text = format!(r#"{{"tag_mm": 30, "tags": [{{"id": 1, "corners_mm": {sq}}}]}}"#);
        let e = Layout::from_json(&text, "s.json").unwrap_err();
        assert_eq!(
            e.to_string(),
            "s.json: a calibration sheet needs at least 4 tags, the layout has 1"
        );
    }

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
        let layout = Layout::from_sheet(&trax_sim::calibration::CalibrationSheet::new(
            trax_sim::calibration::Paper::A4,
        ));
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
        let layout = Layout::from_sheet(&trax_sim::calibration::CalibrationSheet::new(
            trax_sim::calibration::Paper::A4,
        ));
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
