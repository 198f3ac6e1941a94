//! `traxbox doctor`: checks cameras, the serial port and the profile, and says what to fix.
//!
//! `traxbox doctor --preview FILE.png` instead looks through the camera: it grabs a few
//! frames (so auto exposure settles), runs the tracker on the last one, judges it with
//! [`traxbox::setup::check`] (focus, exposure, board tags) and writes the frame with the tags
//! outlined and the advice under it as a PNG; the same sentences are printed. Problems are
//! advice (exit 0); a source that cannot be opened ends with exit status 2.

use anyhow::{anyhow, Result};
#[cfg(unix)]
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use traxbox::spec::{SinkSpec, SourceSpec};

/// Arguments of `traxbox doctor`.
#[derive(clap::Args)]
pub struct DoctorArgs {
    /// Profile to check (default /etc/traxbox/profile.toml when it exists).
    #[arg(long)]
    profile: Option<PathBuf>,
    /// Look through the camera instead: write the last frame, annotated with the set-up
    /// checks (focus, exposure, board tags) and their advice, to this PNG file.
    #[arg(long, value_name = "FILE.png")]
    preview: Option<PathBuf>,
    /// With --preview: the frame source, v4l:/dev/videoN, sim[:SCENARIO] or dir:PATH
    /// (default: camera.device of the profile).
    #[arg(long, requires = "preview")]
    source: Option<String>,
    /// With --preview: frames to grab before judging the last (auto exposure settles).
    #[arg(long, default_value_t = PREVIEW_FRAMES, requires = "preview")]
    frames: u32,
    /// With --preview and a sim source: blur the simulated lens by this Gaussian sigma in
    /// pixels (to see the focus advice).
    #[arg(long, hide = true, requires = "preview")]
    sim_defocus: Option<f64>,
}

/// Frames `doctor --preview` grabs by default before judging the last one.
pub const PREVIEW_FRAMES: u32 = 10;

/// Exit status of `doctor --preview` when the source cannot be opened or gives no frame.
pub const NO_SOURCE_STATUS: i32 = 2;

struct Report {
    problems: Vec<String>,
}

impl Report {
    fn ok(&self, what: &str) {
        println!("  ok    {what}");
    }
    fn bad(&mut self, what: &str, fix: &str) {
        println!("  FAIL  {what}\n        fix: {fix}");
        self.problems.push(what.to_string());
    }
    fn note(&self, what: &str) {
        println!("  note  {what}");
    }
}

/// Groups of the current process, by name, from /etc/group.
#[cfg(unix)]
fn my_groups() -> Vec<(u32, String)> {
    let gids: Vec<u32> = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("Groups:")).map(|l| {
                l[7..]
                    .split_whitespace()
                    .filter_map(|g| g.parse().ok())
                    .collect()
            })
        })
        .unwrap_or_default();
    let names = std::fs::read_to_string("/etc/group").unwrap_or_default();
    gids.into_iter()
        .map(|g| {
            let name = names
                .lines()
                .find_map(|l| {
                    let f: Vec<&str> = l.split(':').collect();
                    (f.len() > 2 && f[2].parse() == Ok(g)).then(|| f[0].to_string())
                })
                .unwrap_or_else(|| g.to_string());
            (g, name)
        })
        .collect()
}

#[cfg(unix)]
fn group_name(gid: u32) -> String {
    std::fs::read_to_string("/etc/group")
        .unwrap_or_default()
        .lines()
        .find_map(|l| {
            let f: Vec<&str> = l.split(':').collect();
            (f.len() > 2 && f[2].parse() == Ok(gid)).then(|| f[0].to_string())
        })
        .unwrap_or_else(|| gid.to_string())
}

/// Why this process may not read and write a device; the message is the fix.
#[derive(Debug, thiserror::Error)]
enum AccessError {
    /// The device's metadata cannot be read (it is missing, or a directory is closed).
    #[error("{}: {error}", path.display())]
    Metadata {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Neither owner, group nor other permissions let this user read and write it (Unix).
    #[cfg_attr(not(unix), allow(dead_code))]
    #[error("add yourself to group {group}: `sudo usermod -aG {group} $USER`, then log out and in (or install board-config/udev/99-traxbox.rules)")]
    Group { group: String },
}

/// Whether this process may read and write `path` (elsewhere than on Unix: that it is
/// there; opening it says the rest).
#[cfg(not(unix))]
fn access(path: &Path) -> Result<(), AccessError> {
    std::fs::metadata(path)
        .map(|_| ())
        .map_err(|error| AccessError::Metadata {
            path: path.to_path_buf(),
            error,
        })
}

/// Whether this process may read and write `path`; on failure, the fix names the group.
#[cfg(unix)]
fn access(path: &Path) -> Result<(), AccessError> {
    let md = std::fs::metadata(path).map_err(|error| AccessError::Metadata {
        path: path.to_path_buf(),
        error,
    })?;
    let uid = std::fs::metadata("/proc/self")
        .map(|m| m.uid())
        .unwrap_or(u32::MAX);
    let mode = md.permissions().mode();
    let rw = |shift: u32| (mode >> shift) & 0o6 == 0o6;
    let ok = uid == 0
        || (md.uid() == uid && rw(6))
        || (my_groups().iter().any(|(g, _)| *g == md.gid()) && rw(3))
        || rw(0);
    if ok {
        Ok(())
    } else {
        Err(AccessError::Group {
            group: group_name(md.gid()),
        })
    }
}

/// Why `doctor --preview` has no frame to judge; each message names the fix.
#[derive(Debug, thiserror::Error)]
enum PreviewSourceError {
    /// The source spec does not parse.
    #[error("{0}{1}")]
    Spec(String, String),
    /// The source would not open.
    #[error("cannot open the frame source {spec}: {error}")]
    Open {
        spec: String,
        error: traxbox::source::SourceError,
    },
    /// The source failed while frames were grabbed.
    #[error("the frame source {spec} failed after {frames} frame(s): {error}")]
    Grab {
        spec: String,
        frames: u32,
        error: traxbox::source::SourceError,
    },
    /// A finite source (a directory) ran out before the frame to judge.
    #[error("the frame source {spec} ended after {frames} frame(s): add frames to it, or use {way}", way = traxbox::feature::NO_CAMERA_SOURCE)]
    Ended { spec: String, frames: u32 },
    /// `--sim-defocus` with a source that is not the simulator.
    #[error("--sim-defocus works with --source sim only (the source is {spec})")]
    DefocusNeedsSim { spec: String },
    /// The tracker cannot be built for this source.
    #[error(transparent)]
    Tracker(#[from] traxbox::daemon::DaemonError),
}

/// `doctor --preview`: grabs frames, judges the last, writes the annotated PNG and prints the
/// summary and every problem's sentence. `Err` only when no frame could be judged.
fn preview(args: &DoctorArgs, file: &Path) -> Result<Result<(), PreviewSourceError>> {
    use trax_tracker::source::FrameSource;
    let (mut profile, name) = super::run::load_profile(args.profile.as_deref())?;
    let spec_text = args
        .source
        .clone()
        .unwrap_or_else(|| profile.camera.device.clone());
    let spec: SourceSpec = match spec_text.parse() {
        Ok(s) => s,
        Err(e) => {
            let from = if args.source.is_some() {
                String::new()
            } else {
                format!(" (from camera.device in {name})")
            };
            return Ok(Err(PreviewSourceError::Spec(
                traxbox::spec::SpecError::to_string(&e),
                from,
            )));
        }
    };
    let mut src = match traxbox::source::AnySource::open(&spec, &profile.camera) {
        Ok(s) => s,
        Err(error) => {
            return Ok(Err(PreviewSourceError::Open {
                spec: spec_text,
                error,
            }))
        }
    };
    if let Some(px) = args.sim_defocus {
        if !src.defocus(px) {
            return Ok(Err(PreviewSourceError::DefocusNeedsSim { spec: spec_text }));
        }
    }
    src.calibrate(&mut profile.camera);
    let roles = profile.tags.board_ids();
    let mut pipeline = match traxbox::daemon::pipeline(&profile, src.size()) {
        Ok(p) => p,
        Err(e) => return Ok(Err(e.into())),
    };
    // A directory holds what it holds: its last frame is judged.
    let wanted = match src.frames_held() {
        Some(n) => args.frames.clamp(1, n.max(1) as u32),
        None => args.frames.max(1),
    };
    let mut grabbed = 0u32;
    loop {
        let frame = match src.next_frame() {
            Ok(Some(f)) => f,
            Ok(None) => {
                return Ok(Err(PreviewSourceError::Ended {
                    spec: spec_text,
                    frames: grabbed,
                }))
            }
            Err(error) => {
                return Ok(Err(PreviewSourceError::Grab {
                    spec: spec_text,
                    frames: grabbed,
                    error,
                }))
            }
        };
        grabbed += 1;
        let report = pipeline.process(&frame.view, frame.timestamp_us)?;
        if grabbed < wanted {
            continue;
        }
        let tags: Vec<traxbox::setup::SeenTag> = report
            .detections()
            .iter()
            .map(|d| traxbox::setup::SeenTag {
                id: d.detection.id,
                corners: d.detection.corners,
            })
            .collect();
        let judged = traxbox::setup::check(&frame.view, &tags, roles);
        let img = traxbox::setup::annotate(&frame.view, &tags, roles, &judged);
        img.save_with_format(file, image::ImageFormat::Png)
            .map_err(|e| {
                anyhow!(
                    "cannot write {}: {e}: check the directory exists and is writable",
                    file.display()
                )
            })?;
        println!(
            "traxbox doctor --preview: frame {grabbed} of {spec_text}, written to {} ({}x{})",
            file.display(),
            img.width(),
            img.height()
        );
        println!("{}", traxbox::setup::summary(&judged));
        if judged.problems.is_empty() {
            println!("no problem: the box is set up well");
        }
        for p in &judged.problems {
            println!("problem: {p}");
        }
        return Ok(Ok(()));
    }
}

/// Runs `traxbox doctor`; exits with an error when something must be fixed.
pub fn main(args: DoctorArgs) -> Result<()> {
    if let Some(file) = args.preview.clone() {
        return match preview(&args, &file)? {
            Ok(()) => Ok(()),
            Err(e) => {
                eprintln!("traxbox: error: {e}");
                std::process::exit(NO_SOURCE_STATUS);
            }
        };
    }
    let mut r = Report {
        problems: Vec::new(),
    };
    println!("traxbox doctor {}", env!("CARGO_PKG_VERSION"));

    println!("profile:");
    let profile = match super::run::load_profile(args.profile.as_deref()) {
        Ok((p, name)) => {
            r.ok(&format!("{name} is valid"));
            Some(p)
        }
        Err(e) => {
            r.bad(
                &format!("{e:#}"),
                "correct the key named above (docs/build-guide.md lists them)",
            );
            None
        }
    };
    let profile = profile.unwrap_or_default();
    if traxbox::feature::SIM
        && profile.camera.device.starts_with("sim")
        && !profile.camera.is_calibrated()
    {
        r.ok("the simulator's lens is known exactly: no calibration needed");
    } else if profile.camera.is_calibrated() {
        let i = profile.camera.effective_intrinsics();
        r.ok(&format!(
            "camera calibrated: fx {:.1} fy {:.1} cx {:.1} cy {:.1} px, distortion {:?}",
            i.fx, i.fy, i.cx, i.cy, profile.camera.distortion
        ));
    } else {
        r.note(&format!(
            "no camera calibration in the profile: poses are approximate (nominal {} deg lens); fix: {}",
            profile.camera.hfov_deg,
            traxbox::feature::HOW_TO_CALIBRATE
        ));
    }

    println!("cameras:");
    list_cameras(&mut r);

    println!("configured source ({}):", profile.camera.device);
    match profile.camera.device.parse::<SourceSpec>() {
        Err(e) => r.bad(&e.0, "set camera.device in the profile"),
        Ok(SourceSpec::V4l(path)) => check_camera(&mut r, &path, &profile),
        Ok(SourceSpec::Sim(_)) if traxbox::feature::SIM => r.ok("the simulator needs no hardware"),
        Ok(SourceSpec::Sim(_)) => r.bad(
            &traxbox::feature::NoSim::SOURCE.to_string(),
            "build traxbox with the `sim` feature, or set camera.device to a camera",
        ),
        Ok(SourceSpec::Dir(d)) => {
            if d.is_dir() {
                r.ok(&format!("frame directory {} exists", d.display()))
            } else {
                r.bad(
                    &format!("frame directory {} is missing", d.display()),
                    "create it or fix camera.device",
                )
            }
        }
    }

    println!("link ({}):", profile.link.sink);
    match profile.link.sink.parse::<SinkSpec>() {
        Err(e) => r.bad(&e.0, "set link.sink in the profile"),
        Ok(SinkSpec::Serial { path, baud }) => {
            let baud = baud.unwrap_or(profile.link.baud);
            if !path.exists() {
                r.bad(
                    &format!("serial port {} does not exist", path.display()),
                    "USB gadget: add dtoverlay=dwc2 to /boot/config.txt and load g_serial (docs/build-guide.md); UART: enable_uart=1",
                );
            } else if let Err(fix) = access(&path) {
                r.bad(
                    &format!("no read/write permission on {}", path.display()),
                    &fix.to_string(),
                );
            } else {
                match serialport::new(path.to_string_lossy(), baud).open() {
                    Ok(_) => r.ok(&format!("{} opens at {baud} baud", path.display())),
                    Err(e) => r.bad(
                        &traxbox::sink::serial_error(&path, baud, e).to_string(),
                        "see the cause above",
                    ),
                }
            }
        }
        Ok(SinkSpec::Tcp(addr)) => match traxbox::tcp::listen(&addr) {
            Ok(_) if addr.port == 0 => r.ok(&format!(
                "{addr} can listen: port 0 takes a free port at each start, so the game needs the one `traxbox run` prints (name a fixed port, e.g. 7319, for a box the game finds by itself)"
            )),
            Ok(_) => r.ok(&format!(
                "{addr} is free to listen on; the game connects with `trax-game --port tcp:HOST:{}` (HOST: this box's name or address)",
                addr.port
            )),
            Err(e) => r.bad(
                &e.to_string(),
                "see the cause above (a traxbox already running holds the port: `systemctl status traxbox`)",
            ),
        },
        Ok(other) => r.ok(&format!("{other:?} needs no hardware")),
    }

    if r.problems.is_empty() {
        println!("all checks passed: start with `traxbox run` (or `systemctl start traxbox`)");
        Ok(())
    } else {
        Err(anyhow!(
            "{} problem(s) to fix, listed above",
            r.problems.len()
        ))
    }
}

#[cfg(feature = "camera")]
fn list_cameras(r: &mut Report) {
    let cams = traxbox::source::v4l::list_cameras();
    if cams.is_empty() {
        r.note("no /dev/video* devices: plug in the webcam (check `dmesg | tail`)");
    }
    for c in cams {
        match c {
            Ok(c) if c.capture => {
                r.ok(&format!("{} {}", c.path.display(), c.card));
                for f in &c.formats {
                    println!("          {f}");
                }
            }
            Ok(c) => r.note(&format!(
                "{} {} (no capture: a metadata node)",
                c.path.display(),
                c.card
            )),
            Err(e) => r.note(&e.to_string()),
        }
    }
}

#[cfg(not(feature = "camera"))]
fn list_cameras(r: &mut Report) {
    let mut n = 0;
    for e in std::fs::read_dir("/dev").into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        if name.starts_with("video") {
            n += 1;
            r.note(&format!("/dev/{name} (formats need camera support)"));
        }
    }
    if n == 0 {
        r.note("no /dev/video* devices");
    }
    r.note("this build has no camera support: `cargo build --release -p traxbox --features camera` (needs libclang-dev)");
}

#[cfg(feature = "camera")]
fn check_camera(r: &mut Report, path: &Path, p: &board_config::Profile) {
    if let Err(fix) = access(path).or_else(|e| if path.exists() { Err(e) } else { Ok(()) }) {
        r.bad(
            &format!("no read/write permission on {}", path.display()),
            &fix.to_string(),
        );
        return;
    }
    let req = traxbox::source::v4l::CameraRequest {
        path: path.to_path_buf(),
        size: (p.camera.width, p.camera.height),
        fps: p.camera.fps,
        formats: p.camera.formats.clone(),
        controls: p.camera.controls,
    };
    match traxbox::source::v4l::check(&req) {
        Ok(g) => r.ok(&format!(
            "{} delivers {}x{} {} at {:.1} fps",
            path.display(),
            g.layout.width,
            g.layout.height,
            g.layout.format,
            g.fps
        )),
        Err(e) => r.bad(&e.to_string(), "see the cause above"),
    }
}

#[cfg(not(feature = "camera"))]
fn check_camera(r: &mut Report, path: &Path, _p: &board_config::Profile) {
    r.bad(
        &traxbox::source::no_camera_message(path),
        if traxbox::feature::SIM {
            "build with --features camera, or set camera.device = \"sim\" to run without a camera"
        } else {
            "build with --features camera, or set camera.device = \"dir:PATH\" to run on saved frames"
        },
    );
}
