//! `traxbox detect`: tags in image files, printed as JSON (or a table), with debug images.

use anyhow::{bail, Context, Result};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;
use trax_tracker::camera::CameraModel;
use trax_tracker::detector::{Detection, Detector};
use trax_tracker::params::{Limits, Params};
use trax_tracker::pipeline::{measure_detections, DetectionReport};
use trax_tracker::table::Roles;
use trax_tracker::view::GrayView;

/// Arguments of `traxbox detect`.
#[derive(clap::Args)]
pub struct DetectArgs {
    /// PNG (or other image) files to read; each is converted to grey.
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Camera intrinsics `fx,fy,cx,cy` in pixels (default: fx = fy = 0.875 x width, centre).
    #[arg(long, value_name = "FX,FY,CX,CY", allow_hyphen_values = true)]
    pub intrinsics: Option<String>,
    /// OpenCV distortion `k1,k2,p1,p2,k3` (default: none).
    #[arg(long, value_name = "K1,K2,P1,P2,K3", allow_hyphen_values = true)]
    pub distortion: Option<String>,
    /// Printed tag side in millimetres (outer black square).
    #[arg(
        long,
        default_value_t = trax_model::tag::SPEC_SIDE_MM,
        value_name = "MM",
        allow_negative_numbers = true
    )]
    pub tag_mm: f32,
    /// Print JSON: {"frames":[{"file","time_ms","tags":[{"id","corners",...}]}]}.
    #[arg(long)]
    pub json: bool,
    /// Write each stage as images: grey, binary, contours, detections.
    #[arg(long, value_name = "DIR")]
    pub debug_dir: Option<PathBuf>,
}

/// Parses `n` comma-separated numbers for option `name`.
pub fn parse_list(text: &str, n: usize, name: &str) -> Result<Vec<f32>> {
    let vals: Result<Vec<f32>, _> = text.split(',').map(|s| s.trim().parse::<f32>()).collect();
    match vals {
        Ok(v) if v.len() == n && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => bail!("--{name} takes {n} comma-separated numbers, got `{text}`"),
    }
}

/// Loads an image file as a tightly packed grey buffer.
pub fn load_grey(path: &Path) -> Result<(Vec<u8>, usize, usize)> {
    let img = image::open(path)
        .with_context(|| format!("cannot read image {}: give a PNG file", path.display()))?;
    let g = img.to_luma8();
    let (w, h) = (g.width() as usize, g.height() as usize);
    Ok((g.into_raw(), w, h))
}

/// Runs `traxbox detect`.
pub fn main(args: DetectArgs) -> Result<()> {
    if !(args.tag_mm.is_finite() && args.tag_mm > 0.0) {
        bail!(
            "--tag-mm must be a positive size in millimetres, got {}",
            args.tag_mm
        );
    }
    let intrinsics = args
        .intrinsics
        .as_deref()
        .map(|s| parse_list(s, 4, "intrinsics"))
        .transpose()?;
    let distortion = args
        .distortion
        .as_deref()
        .map(|s| parse_list(s, 5, "distortion"))
        .transpose()?;
    if let Some(dir) = &args.debug_dir {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create debug directory {}", dir.display()))?;
    }
    let mut detector: Option<Detector> = None;
    let mut frames = Vec::new();
    for file in &args.files {
        let (grey, w, h) = load_grey(file)?;
        let view =
            GrayView::grey(&grey, w, h).map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?;
        if detector.as_ref().map(|d| d.size()) != Some((w, h)) {
            detector = Some(
                Detector::boxed(w, h, Params::default(), Limits::default())
                    .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?,
            );
        }
        let Some(det) = detector.as_mut() else {
            bail!("internal: no detector");
        };
        let start = Instant::now();
        let tags: Vec<Detection> = det
            .detect(&view)
            .map_err(|e| anyhow::anyhow!("{}: {e}", file.display()))?
            .to_vec();
        let time_ms = start.elapsed().as_secs_f64() * 1e3;
        let camera = camera_for(w, h, intrinsics.as_deref(), distortion.as_deref());
        let (reports, table) = measure_detections(&camera, args.tag_mm, &Roles::default(), &tags);
        let tag_json: Vec<Value> = reports.iter().map(tag_to_json).collect();
        if let Some(dir) = &args.debug_dir {
            crate::cmd::detect::debug::write(dir, file, &view, det, &tags)?;
        }
        frames.push(json!({
            "file": file.display().to_string(),
            "time_ms": (time_ms * 1000.0).round() / 1000.0,
            "truncated": det.stats().truncated,
            "board": table.as_ref().ok().map(|t| json!({
                "corners_mm": t.corners_mm.iter().map(|c| json!([round3(c[0]), round3(c[1])])).collect::<Vec<_>>(),
            })),
            "tags": tag_json,
        }));
    }
    if args.json {
        println!("{}", json!({ "frames": frames }));
    } else {
        for f in &frames {
            println!(
                "{}  ({} ms)",
                f["file"].as_str().unwrap_or(""),
                f["time_ms"]
            );
            for t in f["tags"].as_array().into_iter().flatten() {
                println!("  id {:>2}  corners {}", t["id"], t["corners"]);
            }
        }
    }
    Ok(())
}

/// Intrinsics and distortion for pose: as given, or the model's stand-in for an uncalibrated
/// camera ([`CameraModel::default_for`]: fx = fy = 0.875 x width, centred).
pub fn camera_for(w: usize, h: usize, k: Option<&[f32]>, d: Option<&[f32]>) -> CameraModel {
    let mut camera = match k {
        Some(k) => CameraModel::pinhole(k[0], k[1], k[2], k[3]),
        None => CameraModel::default_for(w as f32, h as f32),
    };
    if let Some(d) = d {
        camera.dist = [d[0], d[1], d[2], d[3], d[4]];
    }
    camera
}

fn round3(v: f32) -> f64 {
    (v as f64 * 1000.0).round() / 1000.0
}

/// One tag as JSON: id, corners, bit errors, contrast, area, pose (R rows, t in mm, camera
/// frame) and, with the board in view, its planar pose in board millimetres and degrees.
fn tag_to_json(r: &DetectionReport) -> Value {
    let t = &r.detection;
    let corners: Vec<Value> = t
        .corners
        .iter()
        .map(|c| json!([round3(c[0]), round3(c[1])]))
        .collect();
    let mut v = json!({
        "id": t.id,
        "corners": corners,
        "bit_errors": t.bit_errors,
        "contrast": round3(t.contrast),
        "area": round3(t.area),
    });
    if let Some(p) = &r.pose {
        let rows: Vec<Value> =
            p.r.iter()
                .map(|row| json!([round6(row[0]), round6(row[1]), round6(row[2])]))
                .collect();
        v["pose"] = json!({
            "R": rows,
            "t": [round3(p.t[0]), round3(p.t[1]), round3(p.t[2])],
            "reproj_err_px": round3(p.reproj_err_px),
            "ambiguity": round3(p.ambiguity),
        });
    }
    if let Some(pl) = &r.planar {
        v["planar"] = json!({
            "x_mm": round3(pl.x_mm),
            "y_mm": round3(pl.y_mm),
            "theta_deg": round3(pl.theta_deg),
        });
        v["lifted"] = json!(r.lifted);
    }
    v
}

fn round6(v: f32) -> f64 {
    (v as f64 * 1e6).round() / 1e6
}

pub mod debug {
    //! Stage images for `--debug-dir`: grey, binary, contours and detections.

    use anyhow::{Context, Result};
    use image::{Rgb, RgbImage};
    use std::path::Path;
    use trax_tracker::detector::{Detection, Detector};
    use trax_tracker::sampler::{rot, SquareMap};
    use trax_tracker::view::GrayView;

    fn put(img: &mut RgbImage, x: f32, y: f32, c: [u8; 3]) {
        if x >= 0.0 && y >= 0.0 && (x as u32) < img.width() && (y as u32) < img.height() {
            img.put_pixel(x as u32, y as u32, Rgb(c));
        }
    }

    fn line(img: &mut RgbImage, a: [f32; 2], b: [f32; 2], c: [u8; 3]) {
        let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f32 / n as f32;
            put(img, a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, c);
        }
    }

    fn mark(img: &mut RgbImage, p: [f32; 2], r: i32, c: [u8; 3]) {
        for d in -r..=r {
            put(img, p[0] + d as f32, p[1], c);
            put(img, p[0], p[1] + d as f32, c);
        }
    }

    /// Writes `<stem>-grey.png`, `-binary.png`, `-contours.png` and `-detections.png`.
    pub fn write(
        dir: &Path,
        file: &Path,
        view: &GrayView,
        det: &Detector,
        tags: &[Detection],
    ) -> Result<()> {
        let stem = file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "frame".into());
        let (w, h) = (view.width() as u32, view.height() as u32);
        let grey = RgbImage::from_fn(w, h, |x, y| {
            let v = view.get(x as usize, y as usize);
            Rgb([v, v, v])
        });
        let bin = det.binary();
        let binary = RgbImage::from_fn(w, h, |x, y| {
            if bin.get(x as isize, y as isize) {
                Rgb([0, 0, 0])
            } else {
                Rgb([255, 255, 255])
            }
        });
        let mut contours = binary.clone();
        for b in det.contours().borders() {
            let c = if b.is_hole {
                [0, 160, 255]
            } else {
                [255, 0, 0]
            };
            for p in det.contours().points(b) {
                put(&mut contours, p[0] as f32, p[1] as f32, c);
            }
            if b.is_hole {
                mark(&mut contours, b.centroid, 1, c);
            }
        }
        let mut overlay = grey.clone();
        for t in tags {
            let q = t.corners;
            for i in 0..4 {
                line(&mut overlay, q[i], q[(i + 1) % 4], [0, 255, 0]);
            }
            mark(&mut overlay, q[0], 4, [255, 0, 0]);
            if let Some(m) = SquareMap::new(&q) {
                mark(&mut overlay, m.map(0.5, 0.5), 3, [255, 255, 0]);
                mark(&mut overlay, m.map(0.5, 0.1), 2, [255, 0, 255]);
                for r in 0..3 {
                    for c in 0..3 {
                        let (s, tt) = rot(0, 0.3 + 0.2 * c as f32, 0.3 + 0.2 * r as f32);
                        put(
                            &mut overlay,
                            m.map(s, tt)[0],
                            m.map(s, tt)[1],
                            [0, 200, 255],
                        );
                    }
                }
            }
        }
        for (name, img) in [
            ("grey", &grey),
            ("binary", &binary),
            ("contours", &contours),
            ("detections", &overlay),
        ] {
            let path = dir.join(format!("{stem}-{name}.png"));
            img.save(&path)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }
}
