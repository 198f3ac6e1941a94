//! `traxbox sim`: renders virtual-camera frames with their ground truth.
//!
//! `traxbox sim render` writes `frame-NNNN.png` and `truth.json` into a directory. All frames
//! of one run show the same random scene (from `--seed`); each frame gets fresh sensor noise
//! (noise seed `seed + frame`), so a run is a still table filmed for `--frames` frames.

use anyhow::{bail, Context};
use std::path::{Path, PathBuf};
use trax_sim::{Renderer, Scenario, Scene};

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
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Lighting: indirect, dim, dark_background, direct_spot, half_shadow or gradient.
    #[arg(long, default_value = "indirect")]
    scenario: String,
    /// Number of tags on the table (1..=64).
    #[arg(long, default_value_t = 16)]
    tags: usize,
    /// Number of frames to write (1..=10000).
    #[arg(long, default_value_t = 1)]
    frames: usize,
    /// Frame width in pixels.
    #[arg(long, default_value_t = 640)]
    width: usize,
    /// Frame height in pixels.
    #[arg(long, default_value_t = 480)]
    height: usize,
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
    let scene = Scene::random(a.seed, scenario, a.tags, a.width, a.height)?;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create output directory {}", a.out.display()))?;
    let mut frames = Vec::with_capacity(a.frames);
    for k in 0..a.frames {
        let truth = renderer.render(&scene, a.seed.wrapping_add(k as u64))?;
        let file = format!("frame-{k:04}.png");
        write_png(&a.out.join(&file), renderer.pixels(), a.width, a.height)?;
        frames.push(serde_json::json!({ "file": file, "tags": truth.tags }));
    }
    let cam = &scene.camera;
    let p = &scene.placement;
    let doc = serde_json::json!({
        "camera": {
            "width": cam.width, "height": cam.height,
            "fx": cam.fx, "fy": cam.fy, "cx": cam.cx, "cy": cam.cy,
            "dist": cam.dist,
        },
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
