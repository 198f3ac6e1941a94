//! `traxbox sim`: renders virtual-camera frames with their ground truth.
//!
//! `traxbox sim render` writes `frame-NNNN.png` and `truth.json` into a directory. All frames
//! of one run show the same random scene (from `--seed`); each frame gets fresh sensor noise
//! (noise seed `seed + frame`), so a run is a still table filmed for `--frames` frames.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use trax_sim::calibration::{calibration_views, CalibrationSheet, Paper};
use trax_sim::{Camera, Renderer, Scenario, Scene};

/// Arguments of `traxbox sim`.
#[derive(clap::Args)]
pub struct SimCmd {
    #[command(subcommand)]
    command: SimSub,
}

#[derive(clap::Subcommand)]
enum SimSub {
    /// Render frames of a random scene and their ground truth (truth.json).
    Render(RenderArgs),
}

/// Arguments of `traxbox sim render`.
#[derive(clap::Args)]
struct RenderArgs {
    /// Seed of the scene (and of the frames' noise): the same seed gives the same bytes.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    seed: u64,
    /// Scene: "random" (tags on a table) or "calibration" (views of the calibration sheet,
    /// one per frame, `view-NNNN.png`).
    #[arg(long, default_value = "random")]
    scene: String,
    /// Calibration scene: number of views (1..=200).
    #[arg(long, default_value_t = 16, allow_negative_numbers = true)]
    views: usize,
    /// Calibration scene: paper of the sheet (a4, a3 or letter).
    #[arg(long, default_value = "a4")]
    paper: String,
    /// Camera intrinsics `fx,fy,cx,cy` in pixels (default: the reference webcam).
    #[arg(long, value_name = "FX,FY,CX,CY", allow_hyphen_values = true)]
    intrinsics: Option<String>,
    /// Lens distortion `k1,k2,p1,p2,k3` (default: the reference webcam's mild barrel).
    #[arg(long, value_name = "K1,K2,P1,P2,K3", allow_hyphen_values = true)]
    distortion: Option<String>,
    /// Lighting: indirect, dim, dark_background, direct_spot, half_shadow or gradient.
    #[arg(long, default_value = "indirect")]
    scenario: String,
    /// Number of tags on the table (1..=64).
    #[arg(long, default_value_t = 16, allow_negative_numbers = true)]
    tags: usize,
    /// Number of frames to write (1..=10000).
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    frames: usize,
    /// Frame width in pixels.
    #[arg(long, default_value_t = 640, allow_negative_numbers = true)]
    width: usize,
    /// Frame height in pixels.
    #[arg(long, default_value_t = 480, allow_negative_numbers = true)]
    height: usize,
    /// Calibration scene: also write the views as one PNG contact sheet (quarter size, 4 a row).
    #[arg(long, value_name = "FILE")]
    contact_sheet: Option<PathBuf>,
    /// Output directory (created if missing).
    #[arg(short = 'o', long = "out")]
    out: PathBuf,
}

/// Runs `traxbox sim`.
pub fn main(args: SimCmd) -> anyhow::Result<()> {
    match args.command {
        SimSub::Render(a) => render(a),
    }
}

fn render(a: RenderArgs) -> anyhow::Result<()> {
    let mut camera = Camera::with_size(a.width, a.height);
    if let Some(k) = &a.intrinsics {
        let k = super::detect::parse_list(k, 4, "intrinsics")?;
        (camera.fx, camera.fy, camera.cx, camera.cy) =
            (k[0] as f64, k[1] as f64, k[2] as f64, k[3] as f64);
    }
    if let Some(d) = &a.distortion {
        let d = super::detect::parse_list(d, 5, "distortion")?;
        camera.dist = [d[0], d[1], d[2], d[3], d[4]].map(|v| v as f64);
    }
    camera
        .validate()
        .map_err(|e| anyhow::anyhow!("{e}: fix --width, --height, --intrinsics or --distortion"))?;
    match a.scene.as_str() {
        "random" => {}
        "calibration" => return render_calibration(&a, camera),
        other => bail!("unknown scene {other:?}: use random or calibration"),
    }
    let scenario = Scenario::from_name(&a.scenario)?;
    if a.tags == 0 || a.tags > 64 {
        bail!("--tags {} is out of range: use 1..=64 tags", a.tags);
    }
    if a.frames == 0 || a.frames > 10_000 {
        bail!(
            "--frames {} is out of range: use 1..=10000 frames",
            a.frames
        );
    }
    let mut renderer = Renderer::new(a.width, a.height)
        .with_context(|| format!("cannot render {}x{} frames", a.width, a.height))?;
    let scene = Scene::random_with_camera(a.seed, scenario, a.tags, camera)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create output directory {}", a.out.display()))?;
    let mut frames = Vec::with_capacity(a.frames);
    for k in 0..a.frames {
        let truth = renderer.render(&scene, a.seed.wrapping_add(k as u64))?;
        let file = format!("frame-{k:04}.png");
        write_png(&a.out.join(&file), renderer.pixels(), a.width, a.height)?;
        frames.push(serde_json::json!({ "file": file, "tags": truth.tags }));
    }
    let p = &scene.placement;
    let doc = serde_json::json!({
        "camera": camera_json(&scene.camera),
        "tag_mm": trax_sim::tag::SPEC_SIZE_MM,
        "scenario": scenario.name(),
        "seed": a.seed,
        "surface": scene.surface,
        "placement": {
            "height_mm": p.height_mm, "tilt_deg": p.tilt_deg,
            "target_mm": p.target_mm, "yaw_deg": p.yaw_deg,
        },
        "frames": frames,
    });
    let path = a.out.join("truth.json");
    let text = serde_json::to_string_pretty(&doc)?;
    std::fs::write(&path, text + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    println!(
        "wrote {} frame(s) and truth.json to {} ({} tags, scenario {})",
        a.frames,
        a.out.display(),
        scene.tags.len(),
        scenario.name()
    );
    Ok(())
}

/// The camera object of truth.json: size, intrinsics and distortion.
fn camera_json(cam: &Camera) -> serde_json::Value {
    serde_json::json!({
        "width": cam.width, "height": cam.height,
        "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
        "dist": cam.dist,
    })
}

/// `--scene calibration`: views of the calibration sheet, with each view's sheet pose and
/// tag corners in truth.json.
fn render_calibration(a: &RenderArgs, camera: Camera) -> anyhow::Result<()> {
    if a.views == 0 || a.views > 200 {
        bail!("--views {} is out of range: use 1..=200 views", a.views);
    }
    let paper = Paper::from_name(&a.paper).map_err(|e| anyhow::anyhow!("--paper: {e}"))?;
    let sheet = CalibrationSheet::new(paper);
    let views = calibration_views(&sheet, &camera, a.views, a.seed)?;
    let mut renderer = Renderer::new(camera.width, camera.height)
        .with_context(|| format!("cannot render {}x{} frames", camera.width, camera.height))?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create output directory {}", a.out.display()))?;
    let mut frames = Vec::with_capacity(views.len());
    let (tw, th) = (camera.width / 4, camera.height / 4);
    let cols = views.len().min(4);
    let rows = views.len().div_ceil(4);
    let gap = 4;
    let (cw, ch) = (cols * (tw + gap) + gap, rows * (th + gap) + gap);
    let mut contact = vec![255u8; cw * ch];
    for (k, v) in views.iter().enumerate() {
        let truth = renderer.render(&v.scene, a.seed.wrapping_add(k as u64))?;
        let (x0, y0) = (gap + (k % 4) * (tw + gap), gap + (k / 4) * (th + gap));
        let px = renderer.pixels();
        for y in 0..th {
            for x in 0..tw {
                let mut sum = 0u32;
                for dy in 0..4 {
                    for dx in 0..4 {
                        sum += px[(4 * y + dy) * camera.width + 4 * x + dx] as u32;
                    }
                }
                contact[(y0 + y) * cw + x0 + x] = (sum / 16) as u8;
            }
        }
        let file = format!("view-{k:04}.png");
        write_png(
            &a.out.join(&file),
            renderer.pixels(),
            camera.width,
            camera.height,
        )?;
        let p = &v.scene.placement;
        frames.push(serde_json::json!({
            "file": file,
            "sheet": { "R": v.r, "t": v.t },
            "placement": {
                "height_mm": p.height_mm, "tilt_deg": p.tilt_deg,
                "target_mm": p.target_mm, "yaw_deg": p.yaw_deg,
            },
            "tags": truth.tags,
        }));
    }
    let doc = serde_json::json!({
        "camera": camera_json(&camera),
        "scene": "calibration",
        "paper": paper.name(),
        "layout": sheet.layout_json(),
        "seed": a.seed,
        "frames": frames,
    });
    let path = a.out.join("truth.json");
    let text = serde_json::to_string_pretty(&doc)?;
    std::fs::write(&path, text + "\n")
        .with_context(|| format!("cannot write {}", path.display()))?;
    if let Some(file) = &a.contact_sheet {
        write_png(file, &contact, cw, ch)?;
        println!("wrote contact sheet {}", file.display());
    }
    println!(
        "wrote {} view(s) of the {} calibration sheet and truth.json to {}",
        views.len(),
        paper.name(),
        a.out.display()
    );
    Ok(())
}

/// Writes a GREY frame as an 8-bit greyscale PNG.
pub(crate) fn write_png(
    path: &Path,
    pixels: &[u8],
    width: usize,
    height: usize,
) -> anyhow::Result<()> {
    let img = image::GrayImage::from_raw(width as u32, height as u32, pixels.to_vec())
        .context("frame buffer does not match its size")?;
    img.save(path)
        .with_context(|| format!("cannot write {}", path.display()))
}
