//! `traxbox calibrate`: the camera's intrinsics and distortion from views of the printed
//! calibration sheet, written as a camera profile.
//!
//! From a directory of images (`--images DIR`, PNG or JPEG, grey or colour) every usable one
//! is taken and the others are named with the reason; from a live source (`--source
//! v4l:/dev/video0`) a view is kept whenever the sheet has moved or tilted enough since the
//! last one, with a progress line that names the parts of the image not yet covered.

use anyhow::{anyhow, bail, Context, Result};
use std::path::{Path, PathBuf};
use trax_tracker::source::FrameSource;
use traxbox::calib::{self, Calibration, GreyImage, Layout};
use traxbox::source::AnySource;
use traxbox::spec::SourceSpec;

/// Arguments of `traxbox calibrate`.
#[derive(clap::Args)]
pub struct CalibrateArgs {
    /// Directory of PNG or JPEG views of the sheet (every file is tried).
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with = "source",
        required_unless_present = "source"
    )]
    images: Option<PathBuf>,
    /// Live frames instead of images: v4l:/dev/videoN (needs a build with camera support).
    #[arg(long, value_name = "SOURCE")]
    source: Option<String>,
    /// Sheet layout JSON (from `traxbox tags calibration-sheet --json`); default: the
    /// project's sheet, any paper size.
    #[arg(long, value_name = "FILE")]
    sheet: Option<PathBuf>,
    /// Live: views to collect before calibrating (4..=100).
    #[arg(
        long,
        default_value_t = 20,
        value_name = "N",
        allow_negative_numbers = true
    )]
    views: usize,
    /// Output camera profile (TOML).
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    out: PathBuf,
}

/// The project's calibration sheet on A3 paper, as `traxbox tags calibration-sheet --paper a3
/// --json` prints it: built in, so that a box without the simulator calibrates with the
/// sheet a PC printed (a test keeps it equal to the simulator's sheet).
pub const PROJECT_SHEET: &str = include_str!("../../data/calibration-layout-a3.json");

/// Runs `traxbox calibrate`.
pub fn main(args: CalibrateArgs) -> Result<()> {
    let layout = match &args.sheet {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| {
                format!(
                    "cannot read sheet layout {}: check the path, or leave --sheet out for the project's sheet",
                    p.display()
                )
            })?;
            calib::parse_layout(&text, &p.display().to_string())?
        }
        // The A3 sheet holds the A4 and Letter ones (same pattern, same pitch): any of them
        // matches it, shifted by a few millimetres, which the poses absorb.
        None => calib::parse_layout(PROJECT_SHEET, "the project's A3 sheet")?,
    };
    let (images, skipped) = match (&args.images, &args.source) {
        (Some(dir), _) => read_images(dir)?,
        (None, Some(src)) => (live_views(src, &layout, args.views)?, Vec::new()),
        (None, None) => bail!("give --images DIR or --source v4l:/dev/videoN"),
    };
    println!("{} image(s) read", images.len());
    let cal = calib::calibrate_images(&images, &layout, skipped).map_err(|e| anyhow!("{e}"))?;
    report(&cal);
    let text = profile_text(&cal);
    // What is written must load as a profile: check it before it replaces anything.
    board_config::Profile::from_toml(&text, &args.out.display().to_string())
        .map_err(|e| anyhow!("internal: the calibrated profile does not load: {e}"))?;
    std::fs::write(&args.out, &text)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "wrote {}: use it with `traxbox run --profile {}` or copy its [camera] lines into /etc/traxbox/profile.toml",
        args.out.display(),
        args.out.display()
    );
    Ok(())
}

/// Loads every image in `dir` (sorted by name); unreadable files are skipped with the reason.
/// Files left out, each with the reason.
type Skipped = Vec<(String, String)>;

fn read_images(dir: &Path) -> Result<(Vec<GreyImage>, Skipped)> {
    let entries = std::fs::read_dir(dir).with_context(|| {
        format!(
            "cannot read image directory {}: give a directory of PNG or JPEG views of the sheet",
            dir.display()
        )
    })?;
    let mut files: Vec<PathBuf> = entries
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    let mut images = Vec::new();
    let mut skipped = Vec::new();
    for f in files {
        let name = f
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = f
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        if !matches!(ext.as_str(), "png" | "jpg" | "jpeg") {
            if ext != "json" && ext != "toml" {
                skipped.push((name, "not a PNG or JPEG file".to_string()));
            }
            continue;
        }
        match image::open(&f) {
            Ok(img) => {
                let g = img.to_luma8();
                images.push(GreyImage {
                    name,
                    width: g.width() as usize,
                    height: g.height() as usize,
                    pixels: g.into_raw(),
                });
            }
            Err(e) => skipped.push((name, format!("unreadable: {e}"))),
        }
    }
    if images.is_empty() {
        bail!(
            "no PNG or JPEG images in {}: put views of the calibration sheet there (see docs/build-guide.md)",
            dir.display()
        );
    }
    Ok((images, skipped))
}

/// Collects `n` distinct views of the sheet from a live source, printing progress.
fn live_views(src: &str, layout: &Layout, n: usize) -> Result<Vec<GreyImage>> {
    if !(calib::MIN_VIEWS..=100).contains(&n) {
        bail!(
            "--views {n} is out of range: use {}..=100",
            calib::MIN_VIEWS
        );
    }
    let spec: SourceSpec = src
        .parse()
        .map_err(|e: traxbox::spec::SpecError| anyhow!("{}", e.0))?;
    let camera = board_config::Camera::default();
    let mut source = AnySource::open(&spec, &camera)?;
    let (w, h) = source.size();
    let mut det = calib::sheet_detector(w, h)?;
    println!(
        "hold the sheet in view: fill the picture, tilt it 20-50 degrees toward each side in turn, reach every corner; {n} views needed"
    );
    let mut kept: Vec<GreyImage> = Vec::new();
    let mut last_centres: Vec<[f64; 2]> = Vec::new();
    let mut cells = [false; 48];
    let mut frames = 0u64;
    while kept.len() < n {
        let frame = match source.next_frame() {
            Ok(Some(f)) => f,
            Ok(None) => bail!(
                "the source ended after {} of {n} views: calibrate from fewer with --views {}",
                kept.len(),
                kept.len().max(calib::MIN_VIEWS)
            ),
            Err(e) => bail!("{e}"),
        };
        frames += 1;
        let v = frame.view;
        let mut pixels = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                pixels.push(v.get(x, y));
            }
        }
        let img = GreyImage {
            name: format!("live-{:03}", kept.len() + 1),
            width: w,
            height: h,
            pixels,
        };
        let pts = calib::sheet_points(&mut det, &img, layout, None);
        if pts.tags.len() < 6 {
            if frames.is_multiple_of(30) {
                println!(
                    "  {} tag(s) of the sheet in view: bring the whole sheet into the picture",
                    pts.tags.len()
                );
            }
            continue;
        }
        // A new view must differ from the last one: the sheet's centre moved by a tenth of
        // the image, or its shape changed (tilt) as much.
        let centre = pts.points.iter().fold([0.0, 0.0], |a, p| {
            [
                a[0] + p.1[0] / pts.points.len() as f64,
                a[1] + p.1[1] / pts.points.len() as f64,
            ]
        });
        let moved = last_centres
            .iter()
            .all(|c| (c[0] - centre[0]).hypot(c[1] - centre[1]) > 0.1 * w as f64);
        if !moved {
            continue;
        }
        last_centres.push(centre);
        for p in &pts.points {
            let gx = ((p.1[0] / w as f64 * 8.0) as usize).min(7);
            let gy = ((p.1[1] / h as f64 * 6.0) as usize).min(5);
            cells[gy * 8 + gx] = true;
        }
        let covered = cells.iter().filter(|c| **c).count();
        let bar: String = (0..20)
            .map(|k| {
                if k * n < 20 * (kept.len() + 1) {
                    '#'
                } else {
                    '.'
                }
            })
            .collect();
        println!(
            "[{bar}] view {}/{n}: {} tags, image covered {} %{}",
            kept.len() + 1,
            pts.tags.len(),
            100 * covered / 48,
            missing_corners(&cells)
        );
        kept.push(img);
    }
    Ok(kept)
}

fn missing_corners(cells: &[bool; 48]) -> String {
    let names: Vec<&str> = [
        (0, "top-left"),
        (7, "top-right"),
        (40, "bottom-left"),
        (47, "bottom-right"),
    ]
    .iter()
    .filter(|(c, _)| !cells[*c])
    .map(|(_, n)| *n)
    .collect();
    if names.is_empty() {
        String::new()
    } else {
        format!("; still to reach: {}", names.join(", "))
    }
}

/// Prints the result: parameters with standard errors, RMS, per-view errors, warnings.
fn report(c: &Calibration) {
    for (name, why) in &c.skipped {
        println!("skipped {name}: {why}");
    }
    let l = &c.lens;
    let e = &c.std_err;
    println!(
        "calibrated {}x{} from {} view(s), {} corners: RMS reprojection error {:.3} px",
        c.width,
        c.height,
        c.views.len(),
        c.views.iter().map(|v| v.points).sum::<usize>(),
        c.rms_px
    );
    println!("  fx {:>9.3} +- {:.3} px", l.fx, e[0]);
    println!("  fy {:>9.3} +- {:.3} px", l.fy, e[1]);
    println!("  cx {:>9.3} +- {:.3} px", l.cx, e[2]);
    println!("  cy {:>9.3} +- {:.3} px", l.cy, e[3]);
    for (k, name) in ["k1", "k2", "p1", "p2", "k3"].iter().enumerate() {
        if k == 4 && !c.k3_free {
            println!("  k3 {:>9.5} (held: the views do not show it)", l.dist[4]);
        } else {
            println!("  {name} {:>9.5} +- {:.5}", l.dist[k], e[4 + k]);
        }
    }
    println!("  image covered by corners: {:.0} %", 100.0 * c.coverage);
    for v in &c.views {
        println!(
            "  view {}: {} corners, RMS {:.3} px, max {:.3} px, tilt {:.0} deg{}",
            v.name,
            v.points,
            v.rms_px,
            v.max_px,
            v.pose.tilt_deg(),
            if v.dropped > 0 {
                format!(", {} outlying corner(s) dropped", v.dropped)
            } else {
                String::new()
            }
        );
    }
    for w in &c.warnings {
        println!("warning: {w}");
    }
}

/// The camera profile as TOML: `[camera]` size and distortion, `[camera.intrinsics]`.
pub fn profile_text(c: &Calibration) -> String {
    let l = &c.lens;
    let d = l.dist;
    format!(
        "# traxbox camera profile written by `traxbox calibrate`: {} views, RMS reprojection error {:.3} px.\n\
         # Use it with `traxbox run --profile FILE`, or copy the lines below into the [camera] section of\n\
         # /etc/traxbox/profile.toml (replacing its distortion and any [camera.intrinsics]).\n\
         [camera]\n\
         width = {}\n\
         height = {}\n\
         distortion = [{:.8}, {:.8}, {:.8}, {:.8}, {:.8}]   # k1 k2 p1 p2 k3 (OpenCV order)\n\
         \n\
         [camera.intrinsics]\n\
         fx = {:.4}\n\
         fy = {:.4}\n\
         cx = {:.4}\n\
         cy = {:.4}\n",
        c.views.len(),
        c.rms_px,
        c.width,
        c.height,
        d[0],
        d[1],
        d[2],
        d[3],
        d[4],
        l.fx,
        l.fy,
        l.cx,
        l.cy
    )
}

#[cfg(all(test, feature = "sim"))]
mod tests {
    use super::*;
    use trax_sim::calibration::{CalibrationSheet, Paper};

    #[test]
    fn the_built_in_sheet_is_the_simulators_a3_sheet() {
        let sheet = CalibrationSheet::new(Paper::A3);
        assert_eq!(PROJECT_SHEET.trim_end(), sheet.layout_json().to_string());
        let built_in = calib::parse_layout(PROJECT_SHEET, "built in").expect("reads");
        assert_eq!(built_in, sheet.layout());
        assert!(built_in.tags.len() >= 50, "{} tags", built_in.tags.len());
    }
}
