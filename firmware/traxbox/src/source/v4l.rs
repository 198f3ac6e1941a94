//! V4L2 capture: a webcam in, its Y plane per frame out, read in place from mmap buffers.
//!
//! Opening negotiates the profile's size and rate in the first format of the preference list
//! the driver grants (GREY, else YUYV), and reports what it granted; manual exposure, gain and
//! focus are set where the camera has them. When the camera goes away (unplugged, USB reset)
//! `next_frame` reports the loss once (an error for which [`CameraError::is_gone`] holds),
//! then reopens with back-off.

use crate::capture::{BufferError, Layout};
use board_config::{Controls, PixelFormat};
use std::io;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use trax_tracker::source::{Frame, FrameSource};
use v4l::buffer::Type;
use v4l::io::mmap::Stream;
use v4l::io::traits::CaptureStream;
use v4l::video::Capture;
use v4l::{Device, FourCC};

// Control IDs from linux/v4l2-controls.h.
const CID_AUTOGAIN: u32 = 0x0098_0912;
const CID_GAIN: u32 = 0x0098_0913;
const CID_EXPOSURE_AUTO: u32 = 0x009a_0901;
const CID_EXPOSURE_ABSOLUTE: u32 = 0x009a_0902;
const CID_FOCUS_ABSOLUTE: u32 = 0x009a_090a;
const CID_FOCUS_AUTO: u32 = 0x009a_090c;
/// `V4L2_EXPOSURE_MANUAL` in the exposure_auto menu.
const EXPOSURE_MANUAL: i64 = 1;
/// Buffers queued to the driver: enough that the tracker may take a frame time without losses.
const BUFFERS: u32 = 4;
/// A frame later than this means the camera has stalled or gone.
const FRAME_TIMEOUT: Duration = Duration::from_secs(2);

/// What to ask the camera for.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraRequest {
    /// Device path.
    pub path: PathBuf,
    /// Width and height in pixels.
    pub size: (u32, u32),
    /// Frames per second.
    pub fps: u32,
    /// Pixel formats in order of preference.
    pub formats: Vec<PixelFormat>,
    /// Manual controls to apply.
    pub controls: Controls,
}

/// What the driver granted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Granted {
    /// The buffer layout.
    pub layout: Layout,
    /// Frame rate the driver reports (numerator/denominator of the frame interval inverted).
    pub fps: f32,
}

/// Why the camera cannot be opened or a frame cannot be taken; each message names the fix.
///
/// The system's error is part of the message rather than a separate
/// [`std::error::Error::source`], so that the message names the cause on its own, in the
/// CLI's one line.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// No device at the path, or it went away (unplugged): the source reopens it.
    #[error("no camera at {} ({what}: {error}): plug it in, list cameras with `traxbox doctor`, or pass {way} to run without one", path.display(), way = crate::feature::NO_CAMERA_SOURCE)]
    Missing {
        /// Device path.
        path: PathBuf,
        /// The step that failed, e.g. `open`.
        what: &'static str,
        /// What the system said.
        error: io::Error,
    },
    /// This user may not open the device.
    #[error("no permission to open {}: add yourself to the video group (`sudo usermod -aG video $USER`, then log in again) or install board-config/udev/99-traxbox.rules", path.display())]
    Permission {
        /// Device path.
        path: PathBuf,
        /// The step that failed.
        what: &'static str,
        /// What the system said.
        error: io::Error,
    },
    /// Another program holds the device.
    #[error("camera {p} is busy ({what}): another program is using it; find it with `fuser -v {p}` and stop it", p = path.display())]
    Busy {
        /// Device path.
        path: PathBuf,
        /// The step that failed.
        what: &'static str,
        /// What the system said.
        error: io::Error,
    },
    /// The device stopped answering (a time-out or an I/O error): the source reopens it.
    #[error("camera {} stopped delivering frames ({what}: {error}): check the cable and the power supply", path.display())]
    Stalled {
        /// Device path.
        path: PathBuf,
        /// The step that failed.
        what: &'static str,
        /// What the system said.
        error: io::Error,
    },
    /// Any other failure of a V4L2 call.
    #[error("camera {}: {what} failed: {error}: check it with `traxbox doctor`", path.display())]
    Failed {
        /// Device path.
        path: PathBuf,
        /// The step that failed.
        what: &'static str,
        /// What the system said.
        error: io::Error,
    },
    /// The device cannot stream video (a metadata node, an output device).
    #[error("{} ({card}) is not a streaming capture device: pick another /dev/video* from `traxbox doctor`", path.display())]
    NotCapture {
        /// Device path.
        path: PathBuf,
        /// The driver's name for the card.
        card: String,
    },
    /// None of the profile's formats is offered at the profile's size.
    #[error("camera {} does not offer {}x{} in {wanted}: the driver answered {offered}; set camera.width/height/formats in the profile to a mode `traxbox doctor` lists", path.display(), size.0, size.1)]
    NoMode {
        /// Device path.
        path: PathBuf,
        /// Width and height asked for.
        size: (u32, u32),
        /// The formats asked for, e.g. `GREY or YUYV`.
        wanted: String,
        /// What the driver answered to each, e.g. `640x480 YUYV, 640x480 YUYV`.
        offered: String,
    },
    /// The camera came back from a loss with another format than the loop was built for.
    #[error("camera {} came back with another format ({}x{} {}): restart traxbox", path.display(), layout.width, layout.height, layout.format)]
    FormatChanged {
        /// Device path.
        path: PathBuf,
        /// What the driver granted this time.
        layout: Layout,
    },
    /// No stream is open (a reopen is pending): the source reopens it.
    #[error("camera {} is not open: it is reopened on the next frame", path.display())]
    NotOpen {
        /// Device path.
        path: PathBuf,
    },
    /// A frame's buffer does not hold the negotiated frame: this frame is skipped.
    #[error(transparent)]
    Buffer(#[from] BufferError),
}

impl CameraError {
    /// Whether the device went away and the source will reopen it (the loop carries on).
    pub fn is_gone(&self) -> bool {
        matches!(
            self,
            CameraError::Missing { .. } | CameraError::Stalled { .. } | CameraError::NotOpen { .. }
        )
    }

    /// Whether only this frame is unusable (the loop carries on).
    pub fn is_skip(&self) -> bool {
        matches!(self, CameraError::Buffer(_))
    }
}

/// A device that [`list_cameras`] could not query, with the reason.
#[derive(Debug, thiserror::Error)]
#[error("{}: {error}", path.display())]
pub struct QueryError {
    /// Device path.
    pub path: PathBuf,
    /// Why it could not be queried.
    pub error: CameraError,
}

/// A V4L2 camera as a [`FrameSource`].
pub struct V4lSource {
    request: CameraRequest,
    granted: Granted,
    stream: Option<Stream<'static>>,
    broken: bool,
    backoff: Duration,
}

/// Sorts a failed V4L2 call by its errno: ENODEV (19) and EIO (5) are a lost device.
fn classify(path: &Path, what: &'static str, error: io::Error) -> CameraError {
    let path = path.to_path_buf();
    match (error.kind(), error.raw_os_error()) {
        (io::ErrorKind::NotFound, _) | (_, Some(19)) => CameraError::Missing { path, what, error },
        (io::ErrorKind::PermissionDenied, _) => CameraError::Permission { path, what, error },
        (_, Some(16)) => CameraError::Busy { path, what, error },
        (io::ErrorKind::TimedOut, _) | (_, Some(5)) => CameraError::Stalled { path, what, error },
        _ => CameraError::Failed { path, what, error },
    }
}

fn pixel_format_of(fourcc: FourCC) -> Option<PixelFormat> {
    match &fourcc.repr {
        b"GREY" => Some(PixelFormat::Grey),
        b"YUYV" => Some(PixelFormat::Yuyv),
        _ => None,
    }
}

impl V4lSource {
    /// Opens the camera, negotiates a format and starts nothing yet (streaming starts with
    /// the first frame). Errors carry the cause and the fix.
    pub fn open(request: CameraRequest) -> Result<V4lSource, CameraError> {
        let (stream, granted) = open_stream(&request)?;
        Ok(V4lSource {
            request,
            granted,
            stream: Some(stream),
            broken: false,
            backoff: Duration::from_millis(250),
        })
    }

    /// What the driver granted at the last (re)open.
    pub fn granted(&self) -> Granted {
        self.granted
    }

    /// Reopens after the camera went away, waiting longer after each failed attempt (up to 8 s).
    fn reopen(&mut self) -> Result<(), CameraError> {
        self.stream = None;
        loop {
            std::thread::sleep(self.backoff);
            match open_stream(&self.request) {
                Ok((stream, granted)) => {
                    if granted.layout != self.granted.layout {
                        return Err(CameraError::FormatChanged {
                            path: self.request.path.clone(),
                            layout: granted.layout,
                        });
                    }
                    crate::info!("camera {} is back", self.request.path.display());
                    self.stream = Some(stream);
                    self.backoff = Duration::from_millis(250);
                    return Ok(());
                }
                Err(e) if e.is_gone() => {
                    crate::debug!("{e}; retrying in {:?}", self.backoff * 2);
                    self.backoff = (self.backoff * 2).min(Duration::from_secs(8));
                }
                Err(e) => return Err(e),
            }
        }
    }
}

fn open_stream(req: &CameraRequest) -> Result<(Stream<'static>, Granted), CameraError> {
    let path = &req.path;
    let dev = Device::with_path(path).map_err(|e| classify(path, "open", e))?;
    let caps = dev
        .query_caps()
        .map_err(|e| classify(path, "query capabilities", e))?;
    // V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING
    if caps.capabilities.bits() & 0x1 == 0 || caps.capabilities.bits() & 0x0400_0000 == 0 {
        return Err(CameraError::NotCapture {
            path: path.clone(),
            card: caps.card,
        });
    }
    let mut granted = None;
    let mut offered = Vec::new();
    for &want in &req.formats {
        let fmt = v4l::Format::new(req.size.0, req.size.1, FourCC::new(&want.fourcc()));
        let got = dev
            .set_format(&fmt)
            .map_err(|e| classify(path, "set format", e))?;
        offered.push(format!("{}x{} {}", got.width, got.height, got.fourcc));
        if pixel_format_of(got.fourcc) != Some(want) || (got.width, got.height) != req.size {
            // Webcams without GREY answer YUYV here; say so, as the next format is tried.
            crate::info!(
                "camera {}: asked for {}x{} {want}, the driver answered {}x{} {}",
                path.display(),
                req.size.0,
                req.size.1,
                got.width,
                got.height,
                got.fourcc
            );
        }
        if pixel_format_of(got.fourcc) == Some(want) && (got.width, got.height) == req.size {
            granted = Some(Layout {
                format: want,
                width: got.width as usize,
                height: got.height as usize,
                bytes_per_line: got.stride as usize,
            });
            break;
        }
    }
    let Some(layout) = granted else {
        return Err(CameraError::NoMode {
            path: path.clone(),
            size: req.size,
            wanted: req
                .formats
                .iter()
                .map(|f| f.to_string())
                .collect::<Vec<_>>()
                .join(" or "),
            offered: offered.join(", "),
        });
    };
    let params = dev
        .set_params(&v4l::video::capture::Parameters::with_fps(req.fps))
        .map_err(|e| classify(path, "set frame rate", e))?;
    let fps = if params.interval.numerator == 0 {
        0.0
    } else {
        params.interval.denominator as f32 / params.interval.numerator as f32
    };
    apply_controls(&dev, path, &req.controls);
    let mut stream = Stream::with_buffers(&dev, Type::VideoCapture, BUFFERS)
        .map_err(|e| classify(path, "map buffers", e))?;
    stream.set_timeout(FRAME_TIMEOUT);
    // Many drivers (HDMI inputs, fixed-rate sensors) keep their own rate: say what it is.
    let asked = if (fps - req.fps as f32).abs() > 0.5 {
        format!(" (asked for {})", req.fps)
    } else {
        String::new()
    };
    crate::info!(
        "camera {} ({}): granted {}x{} {} at {:.1} fps{asked}, {} bytes per line",
        path.display(),
        caps.card,
        layout.width,
        layout.height,
        layout.format,
        fps,
        layout.stride()
    );
    Ok((stream, Granted { layout, fps }))
}

/// Sets the manual controls the camera has; a control it lacks is logged and skipped.
fn apply_controls(dev: &Device, path: &Path, c: &Controls) {
    let have: Vec<u32> = dev
        .query_controls()
        .map(|v| v.into_iter().map(|d| d.id).collect())
        .unwrap_or_default();
    let set = |id: u32, value: i64, name: &str| {
        if !have.contains(&id) {
            crate::warn!(
                "camera {} has no {name} control; leaving it",
                path.display()
            );
            return;
        }
        let ctrl = v4l::control::Control {
            id,
            value: v4l::control::Value::Integer(value),
        };
        if let Err(e) = dev.set_control(ctrl) {
            crate::warn!(
                "camera {}: setting {name} = {value} failed: {e}",
                path.display()
            );
        }
    };
    if let Some(e) = c.exposure {
        set(CID_EXPOSURE_AUTO, EXPOSURE_MANUAL, "manual exposure");
        set(CID_EXPOSURE_ABSOLUTE, e as i64, "exposure");
    }
    if let Some(g) = c.gain {
        if have.contains(&CID_AUTOGAIN) {
            set(CID_AUTOGAIN, 0, "auto gain");
        }
        set(CID_GAIN, g as i64, "gain");
    }
    if let Some(f) = c.focus {
        if have.contains(&CID_FOCUS_AUTO) {
            set(CID_FOCUS_AUTO, 0, "auto focus");
        }
        set(CID_FOCUS_ABSOLUTE, f as i64, "focus");
    }
}

impl FrameSource for V4lSource {
    type Error = CameraError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, CameraError> {
        if self.broken || self.stream.is_none() {
            self.reopen()?;
            self.broken = false;
        }
        let layout = self.granted.layout;
        let path = &self.request.path;
        let Some(stream) = self.stream.as_mut() else {
            return Err(CameraError::NotOpen { path: path.clone() });
        };
        match CaptureStream::next(stream) {
            Ok((buf, meta)) => {
                let used = (meta.bytesused as usize).min(buf.len());
                let view = layout.view(&buf[..used])?;
                let timestamp_us =
                    meta.timestamp.sec as u64 * 1_000_000 + meta.timestamp.usec as u64;
                Ok(Some(Frame {
                    view,
                    timestamp_us,
                    sequence: meta.sequence as u64,
                }))
            }
            Err(e) => {
                // Field-disjoint from the stream borrow: the reopen happens on the next call.
                self.broken = true;
                Err(classify(path, "capture", e))
            }
        }
    }

    fn size(&self) -> (usize, usize) {
        (self.granted.layout.width, self.granted.layout.height)
    }
}

/// One camera as `traxbox doctor` lists it.
#[derive(Debug, Clone)]
pub struct CameraInfo {
    /// Device path.
    pub path: PathBuf,
    /// The driver's name for the card.
    pub card: String,
    /// Formats with their discrete sizes, e.g. `YUYV: 640x480 320x240`.
    pub formats: Vec<String>,
    /// Whether it can capture (metadata nodes of UVC cameras cannot).
    pub capture: bool,
}

/// Lists `/dev/video*` with their formats; a device that cannot be queried gets the reason.
pub fn list_cameras() -> Vec<Result<CameraInfo, QueryError>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir("/dev")
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("video"))
                })
                .collect()
        })
        .unwrap_or_default();
    paths.sort();
    paths
        .into_iter()
        .map(|p| describe(&p).map_err(|error| QueryError { path: p, error }))
        .collect()
}

/// Queries one device for `traxbox doctor`.
pub fn describe(path: &Path) -> Result<CameraInfo, CameraError> {
    let dev = Device::with_path(path).map_err(|e| classify(path, "open", e))?;
    let caps = dev
        .query_caps()
        .map_err(|e| classify(path, "query capabilities", e))?;
    let capture = caps.capabilities.bits() & 0x1 != 0;
    let mut formats = Vec::new();
    if capture {
        for f in dev.enum_formats().unwrap_or_default() {
            let sizes: Vec<String> = dev
                .enum_framesizes(f.fourcc)
                .unwrap_or_default()
                .into_iter()
                .map(|s| size_text(&s.size))
                .collect();
            formats.push(format!(
                "{} ({}): {}",
                f.fourcc,
                f.description,
                sizes.join(" ")
            ));
        }
    }
    Ok(CameraInfo {
        path: path.to_path_buf(),
        card: caps.card,
        formats,
        capture,
    })
}

/// One `VIDIOC_ENUM_FRAMESIZES` answer as text. A stepwise range stays a range: listed size
/// by size, vivid's 16x16..16384x16384 in steps of 2 would be 67 million entries.
fn size_text(size: &v4l::framesize::FrameSizeEnum) -> String {
    match size {
        v4l::framesize::FrameSizeEnum::Discrete(d) => format!("{}x{}", d.width, d.height),
        v4l::framesize::FrameSizeEnum::Stepwise(s) => format!(
            "{}x{}..{}x{} (steps {}x{})",
            s.min_width, s.min_height, s.max_width, s.max_height, s.step_width, s.step_height
        ),
    }
}

/// Opens the camera once and reads one frame: `traxbox doctor`'s check of the configured one.
pub fn check(request: &CameraRequest) -> Result<Granted, CameraError> {
    let started = Instant::now();
    let mut src = V4lSource::open(request.clone())?;
    let granted = src.granted();
    src.next_frame()?;
    crate::debug!("first frame after {:?}", started.elapsed());
    Ok(granted)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errno_sorts_lost_from_fatal_and_keeps_the_fix() {
        let p = Path::new("/dev/video7");
        let e = classify(p, "open", io::Error::from_raw_os_error(19));
        assert!(
            matches!(e, CameraError::Missing { what: "open", .. }),
            "{e:?}"
        );
        assert!(e.is_gone() && !e.is_skip());
        assert!(
            e.to_string()
                .starts_with("no camera at /dev/video7 (open: ")
                && e.to_string().ends_with(&format!(
                    "or pass {} to run without one",
                    crate::feature::NO_CAMERA_SOURCE
                )),
            "{e}"
        );
        let e = classify(p, "capture", io::Error::from_raw_os_error(5));
        assert!(
            matches!(e, CameraError::Stalled { .. }) && e.is_gone(),
            "{e:?}"
        );
        let e = classify(p, "open", io::Error::from_raw_os_error(16));
        assert!(
            matches!(e, CameraError::Busy { .. }) && !e.is_gone(),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "camera /dev/video7 is busy (open): another program is using it; find it with `fuser -v /dev/video7` and stop it"
        );
        let e = classify(p, "open", io::Error::from_raw_os_error(13));
        assert!(
            matches!(e, CameraError::Permission { .. }) && !e.is_gone(),
            "{e:?}"
        );
        let e = classify(p, "set format", io::Error::from_raw_os_error(22));
        assert!(
            matches!(
                e,
                CameraError::Failed {
                    what: "set format",
                    ..
                }
            ),
            "{e:?}"
        );
        let layout = Layout {
            format: PixelFormat::Yuyv,
            width: 4,
            height: 2,
            bytes_per_line: 8,
        };
        let e = CameraError::from(layout.view(&[0u8; 10]).unwrap_err());
        assert!(e.is_skip() && !e.is_gone(), "{e:?}");
        assert!(
            e.to_string()
                .starts_with("camera delivered a 10 byte buffer"),
            "{e}"
        );
    }
}
