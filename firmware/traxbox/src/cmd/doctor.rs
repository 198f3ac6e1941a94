//! `traxbox doctor`: checks cameras, the serial port and the profile, and says what to fix.

use anyhow::{anyhow, Result};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use traxbox::spec::{SinkSpec, SourceSpec};

/// Arguments of `traxbox doctor`.
#[derive(clap::Args)]
pub struct DoctorArgs {
    /// Profile to check (default /etc/traxbox/profile.toml when it exists).
    #[arg(long)]
    profile: Option<PathBuf>,
}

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
    /// Neither owner, group nor other permissions let this user read and write it.
    #[error("add yourself to group {group}: `sudo usermod -aG {group} $USER`, then log out and in (or install board-config/udev/99-traxbox.rules)")]
    Group { group: String },
}

/// Whether this process may read and write `path`; on failure, the fix names the group.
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

/// Runs `traxbox doctor`; exits with an error when something must be fixed.
pub fn main(args: DoctorArgs) -> Result<()> {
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
    if profile.camera.device.starts_with("sim") && !profile.camera.is_calibrated() {
        r.ok("the simulator's lens is known exactly: no calibration needed");
    } else if profile.camera.is_calibrated() {
        let i = profile.camera.effective_intrinsics();
        r.ok(&format!(
            "camera calibrated: fx {:.1} fy {:.1} cx {:.1} cy {:.1} px, distortion {:?}",
            i.fx, i.fy, i.cx, i.cy, profile.camera.distortion
        ));
    } else {
        r.note(&format!(
            "no camera calibration in the profile: poses are approximate (nominal {} deg lens); fix: `traxbox calibrate --images DIR -o camera.toml` (docs/build-guide.md)",
            profile.camera.hfov_deg
        ));
    }

    println!("cameras:");
    list_cameras(&mut r);

    println!("configured source ({}):", profile.camera.device);
    match profile.camera.device.parse::<SourceSpec>() {
        Err(e) => r.bad(&e.0, "set camera.device in the profile"),
        Ok(SourceSpec::V4l(path)) => check_camera(&mut r, &path, &profile),
        Ok(SourceSpec::Sim(_)) => r.ok("the simulator needs no hardware"),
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
        "build with --features camera, or set camera.device = \"sim\" to run without a camera",
    );
}
