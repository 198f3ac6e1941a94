//! Image glue: grey images of the sheet in; detections through the tracker, matched to the
//! layout, and a calibration out.

use super::layout::Layout;
use super::lens::{max_distortion_px, Lens};
use super::matching::{Seen, ViewPoints};
use super::{calibrate, CalibError, Calibration};
use trax_tracker::camera::CameraModel;
use trax_tracker::detector::Detector;
use trax_tracker::params::{Limits, Params};
use trax_tracker::view::GrayView;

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
