//! `traxbox tags`: the trax9 dictionary as data, single tag images and printable sheets.
//!
//! The list needs only the dictionary (trax-model's, through the tracker); images and sheets
//! are drawn by trax-sim, so without the `sim` feature they fail with
//! [`traxbox::feature::NoSim::TAG_PRINTING`].

use std::path::PathBuf;
use trax_tracker::code::{CODES, DICTIONARY_LEN, FAMILY};
#[cfg(not(feature = "sim"))]
use traxbox::feature::NoSim;
#[cfg(feature = "sim")]
use {
    anyhow::{bail, Context},
    std::path::Path,
    trax_sim::calibration::{CalibrationSheet, Paper},
    trax_sim::sheet::{sheet_pages, SheetTag},
    trax_sim::Ink,
};

/// Arguments of `traxbox tags`; without the `sim` feature only `list` runs.
#[derive(clap::Args)]
pub struct TagsCmd {
    #[command(subcommand)]
    command: TagsSub,
}

#[derive(clap::Subcommand)]
#[cfg_attr(not(feature = "sim"), allow(dead_code))]
enum TagsSub {
    /// List the dictionary: ID and 9-bit code (bit b = 3 * row + col, set = ink).
    List {
        /// Print {"family": ..., "codes": [{"id": .., "bits": ..}, ...]} instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Draw one tag face-on as a greyscale PNG with its quiet zone.
    Render {
        /// Tag ID.
        #[arg(long, allow_negative_numbers = true)]
        id: u16,
        /// Side of the outer square in pixels (10..=4000); the quiet zone adds a tenth on each side.
        #[arg(long, default_value_t = 500, allow_negative_numbers = true)]
        px: usize,
        /// Output PNG file.
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
    },
    /// Write the camera calibration sheet (SVG at true scale), or print its layout as JSON.
    CalibrationSheet {
        /// Output SVG (not needed with --json).
        #[arg(short = 'o', long = "out", required_unless_present = "json")]
        out: Option<PathBuf>,
        /// Paper size: a4, a3 or letter.
        #[arg(long, default_value = "a4")]
        paper: String,
        /// Print {"family", "tag_mm", "tags": [{"id", "corners_mm": [[x, y] x 4]}]}: corners
        /// TL, TR, BR, BL in mm, x right and y down from the page's top-left corner.
        #[arg(long)]
        json: bool,
    },
    /// Write printable A4 SVG sheets of the whole dictionary at true scale (50 mm tags).
    Sheet {
        /// Output SVG; pages after the first go to NAME-2.svg, NAME-3.svg, ...
        #[arg(short = 'o', long = "out")]
        out: PathBuf,
    },
}

/// Runs `traxbox tags`.
pub fn main(args: TagsCmd) -> anyhow::Result<()> {
    match args.command {
        TagsSub::List { json } => list(json),
        #[cfg(feature = "sim")]
        TagsSub::Render { id, px, out } => render(id, px, &out),
        #[cfg(feature = "sim")]
        TagsSub::Sheet { out } => sheet(&out),
        #[cfg(feature = "sim")]
        TagsSub::CalibrationSheet { out, paper, json } => {
            calibration_sheet(out.as_deref(), &paper, json)
        }
        #[cfg(not(feature = "sim"))]
        TagsSub::Render { .. } | TagsSub::Sheet { .. } | TagsSub::CalibrationSheet { .. } => {
            Err(NoSim::TAG_PRINTING.into())
        }
    }
}

fn list(json: bool) -> anyhow::Result<()> {
    if json {
        let codes: Vec<_> = CODES
            .iter()
            .enumerate()
            .map(|(id, &bits)| serde_json::json!({ "id": id, "bits": bits }))
            .collect();
        println!(
            "{}",
            serde_json::json!({ "family": FAMILY, "codes": codes })
        );
        return Ok(());
    }
    println!("{FAMILY}: {DICTIONARY_LEN} codes (bit b = 3 * row + col, row 0 next to the slot)");
    for (id, &bits) in CODES.iter().enumerate() {
        let rows: Vec<String> = (0..3)
            .map(|r| {
                (0..3)
                    .map(|c| {
                        if bits >> (3 * r + c) & 1 == 1 {
                            '#'
                        } else {
                            '.'
                        }
                    })
                    .collect()
            })
            .collect();
        println!(
            "{id:>3}  {bits:>3}  0b{bits:09b}  {}  {}",
            rows.join(" "),
            default_role(id as u16)
        );
    }
    Ok(())
}

#[cfg(feature = "sim")]
fn calibration_sheet(out: Option<&Path>, paper: &str, json: bool) -> anyhow::Result<()> {
    let paper = Paper::from_name(paper).map_err(|e| anyhow::anyhow!("--paper: {e}"))?;
    let sheet = CalibrationSheet::new(paper);
    if json {
        println!("{}", sheet.layout_json());
    }
    if let Some(out) = out {
        std::fs::write(out, sheet.svg()?)
            .with_context(|| format!("cannot write {}", out.display()))?;
        let (rows, cols) = paper.grid();
        let msg = format!(
            "wrote {} ({} paper, {rows} x {cols} tags of {} mm): print at 100 % and check the {} mm scale bar",
            out.display(),
            paper.name(),
            sheet.tag_mm,
            trax_sim::calibration::SCALE_BAR_MM
        );
        if json {
            eprintln!("{msg}");
        } else {
            println!("{msg}");
        }
    }
    Ok(())
}

#[cfg(feature = "sim")]
fn check_id(id: u16) -> anyhow::Result<()> {
    if id as usize >= DICTIONARY_LEN {
        bail!(
            "tag ID {id} is not in the {FAMILY} dictionary: valid IDs are 0..={}",
            DICTIONARY_LEN - 1
        );
    }
    Ok(())
}

#[cfg(feature = "sim")]
fn render(id: u16, px: usize, out: &Path) -> anyhow::Result<()> {
    check_id(id)?;
    let (side, pixels) = trax_sim::tag::rasterize(id, px)?;
    super::sim::write_png(out, &pixels, side, side)?;
    println!(
        "wrote tag {id} ({side}x{side} px, outer square {px} px) to {}",
        out.display()
    );
    Ok(())
}

/// The default role of tag `id` (board-config's tag-roles profile may assign others), as
/// the list and the sheets name it.
pub fn default_role(id: u16) -> &'static str {
    match id {
        0 => "board upper-left",
        1 => "board upper-right",
        2 => "board lower-right",
        3 => "start",
        _ => "track",
    }
}

/// The ink a sheet prints tag `id` in: board and start tags black, track tags alternately
/// dark blue and dark green.
#[cfg(feature = "sim")]
pub fn default_ink(id: u16) -> Ink {
    match id {
        0..=3 => Ink::Black,
        n if n % 2 == 0 => Ink::DarkBlue,
        _ => Ink::DarkGreen,
    }
}

/// `sheet.svg`, `sheet-2.svg`, ... for page 1, 2, ...
#[cfg(feature = "sim")]
fn page_path(out: &Path, page: usize) -> PathBuf {
    if page == 0 {
        return out.to_path_buf();
    }
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("sheet");
    out.with_file_name(format!("{stem}-{}.svg", page + 1))
}

#[cfg(feature = "sim")]
fn sheet(out: &Path) -> anyhow::Result<()> {
    let tags: Vec<SheetTag> = (0..DICTIONARY_LEN as u16)
        .map(|id| SheetTag {
            id,
            role: default_role(id).into(),
            ink: default_ink(id),
        })
        .collect();
    let pages = sheet_pages(&tags)?;
    for (k, page) in pages.iter().enumerate() {
        let path = page_path(out, k);
        std::fs::write(&path, page).with_context(|| format!("cannot write {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
