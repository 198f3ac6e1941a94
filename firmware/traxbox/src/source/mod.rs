//! Frame sources for the daemon: the simulator, a PNG directory and (with `camera`) V4L2.
//!
//! One module per kind, each with its own typed error and no import of this module:
//!
//! - `sim`: the simulator, which is trax-sim's `SimSource` itself (built, calibrated and
//!   paced here), so the daemon and the demo share one virtual camera (`sim` feature;
//!   without it `sim` sources fail with [`NoSim`]);
//! - [`dir`]: a directory of PNG frames ([`DirSource`], [`DirError`]);
//! - [`v4l`]: a V4L2 camera ([`v4l::V4lSource`], [`v4l::CameraError`]; `camera` feature).
//!
//! This module chooses among them at run time ([`AnySource`]) and joins their errors into
//! [`SourceError`], whose [`SourceError::kind`] tells the loop whether to carry on (a skipped
//! frame, a camera that went away) or to stop with the message.

pub mod dir;
#[cfg(feature = "sim")]
pub mod sim;
#[cfg(feature = "camera")]
pub mod v4l;

pub use crate::feature::NoSim;
pub use dir::{DirError, DirSource};
#[cfg(feature = "sim")]
pub use sim::SimCameraError;

use crate::spec::SourceSpec;
use std::path::{Path, PathBuf};
#[cfg(feature = "sim")]
use trax_sim::SimSource;
use trax_tracker::source::{Frame, FrameSource};

/// What the loop should do about a source error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceErrorKind {
    /// This frame is unusable; the next may be fine.
    Skip,
    /// The device went away; the source reopens it on the next call.
    Gone,
    /// The source cannot go on: stop with the message.
    Fatal,
}

/// Any source's error; its message names the cause and the fix.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    /// The PNG directory or one of its frames (fatal).
    #[error(transparent)]
    Dir(#[from] DirError),
    /// The simulator (fatal).
    #[cfg(feature = "sim")]
    #[error(transparent)]
    Sim(#[from] SimCameraError),
    /// `sim[:SCENARIO]` asked of a build without the `sim` feature (fatal).
    #[error(transparent)]
    NoSim(#[from] NoSim),
    /// The camera: see [`v4l::CameraError::is_gone`] and [`v4l::CameraError::is_skip`].
    #[cfg(feature = "camera")]
    #[error(transparent)]
    Camera(#[from] v4l::CameraError),
    /// `v4l:PATH` asked of a build without the `camera` feature (fatal).
    #[error("source v4l:{} needs camera support, which this build of traxbox lacks: rebuild with `cargo build --release -p traxbox --features camera` (needs libclang-dev: `sudo apt-get install libclang-dev`), or use {way}", path.display(), way = crate::feature::NO_CAMERA_SOURCE)]
    NoCameraSupport {
        /// The device asked for.
        path: PathBuf,
    },
    /// A fatal error of a [`FrameSource`] outside this crate (a test's replay, the demo's
    /// camera), with its message; see [`SourceError::fatal`].
    #[error("{0}")]
    External(String),
}

impl SourceError {
    /// A fatal error with this message, for sources outside this crate.
    pub fn fatal(message: impl Into<String>) -> SourceError {
        SourceError::External(message.into())
    }

    /// What the loop should do about it.
    pub fn kind(&self) -> SourceErrorKind {
        match self {
            #[cfg(feature = "camera")]
            SourceError::Camera(e) if e.is_gone() => SourceErrorKind::Gone,
            #[cfg(feature = "camera")]
            SourceError::Camera(e) if e.is_skip() => SourceErrorKind::Skip,
            _ => SourceErrorKind::Fatal,
        }
    }
}

#[cfg(feature = "sim")]
impl From<trax_sim::SimError> for SourceError {
    /// A simulator that fails to render: the daemon runs [`SimSource`] directly.
    fn from(e: trax_sim::SimError) -> SourceError {
        SourceError::Sim(SimCameraError::Simulator(e))
    }
}

/// Any of the daemon's sources, chosen at run time from a [`SourceSpec`].
pub enum AnySource {
    /// The simulator, paced like a camera.
    #[cfg(feature = "sim")]
    Sim {
        /// The virtual camera (boxed: its renderer state is large).
        sim: Box<SimSource>,
        /// When its frames are due.
        pace: sim::Pace,
    },
    /// A PNG directory.
    Dir(DirSource),
    /// A V4L2 camera.
    #[cfg(feature = "camera")]
    V4l(v4l::V4lSource),
}

impl AnySource {
    /// Opens the source `spec` names at the profile's size and rate.
    pub fn open(
        spec: &SourceSpec,
        camera: &board_config::Camera,
    ) -> Result<AnySource, SourceError> {
        check_available(spec)?;
        let (w, h) = (camera.width as usize, camera.height as usize);
        match spec {
            // Paced like a camera, so a pty or serial sink sees the real frame rate.
            #[cfg(feature = "sim")]
            SourceSpec::Sim(name) => Ok(AnySource::Sim {
                sim: Box::new(sim::open(name.as_deref(), camera.fps, 1)?),
                pace: sim::Pace::start_now(),
            }),
            #[cfg(not(feature = "sim"))]
            SourceSpec::Sim(_) => Err(NoSim::SOURCE.into()),
            SourceSpec::Dir(dir) => Ok(AnySource::Dir(DirSource::open(dir, w, h, camera.fps)?)),
            #[cfg(feature = "camera")]
            SourceSpec::V4l(path) => {
                Ok(AnySource::V4l(v4l::V4lSource::open(v4l::CameraRequest {
                    path: path.clone(),
                    size: (camera.width, camera.height),
                    fps: camera.fps,
                    formats: camera.formats.clone(),
                    controls: camera.controls,
                })?))
            }
            #[cfg(not(feature = "camera"))]
            SourceSpec::V4l(p) => Err(SourceError::NoCameraSupport { path: p.clone() }),
        }
    }

    /// For the simulator, fills in its exact lens calibration (see `sim::calibrate`); any
    /// other source leaves `camera` as it is.
    #[cfg_attr(not(feature = "sim"), allow(unused_variables))]
    pub fn calibrate(&self, camera: &mut board_config::Camera) {
        #[cfg(feature = "sim")]
        if let AnySource::Sim { sim, .. } = self {
            sim::calibrate(sim, camera);
        }
    }

    /// How many frames a finite source holds (a directory); `None` for a camera or the
    /// simulator, which go on.
    pub fn frames_held(&self) -> Option<usize> {
        match self {
            AnySource::Dir(d) => Some(d.len()),
            #[cfg(feature = "sim")]
            AnySource::Sim { .. } => None,
            #[cfg(feature = "camera")]
            AnySource::V4l(_) => None,
        }
    }

    /// Blurs the simulator's lens by a Gaussian of sigma `px` pixels; `false`, and nothing
    /// done, for any other source.
    #[cfg_attr(not(feature = "sim"), allow(unused_variables))]
    pub fn defocus(&mut self, px: f64) -> bool {
        #[cfg(feature = "sim")]
        if let AnySource::Sim { sim, .. } = self {
            sim.scene_mut().defocus_px = px;
            return true;
        }
        false
    }
}

impl FrameSource for AnySource {
    type Error = SourceError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SourceError> {
        match self {
            #[cfg(feature = "sim")]
            AnySource::Sim { sim, pace } => {
                pace.wait(sim);
                Ok(sim.next_frame()?)
            }
            AnySource::Dir(s) => Ok(s.next_frame()?),
            #[cfg(feature = "camera")]
            AnySource::V4l(s) => Ok(s.next_frame()?),
        }
    }

    fn size(&self) -> (usize, usize) {
        match self {
            #[cfg(feature = "sim")]
            AnySource::Sim { sim, .. } => sim.size(),
            AnySource::Dir(s) => s.size(),
            #[cfg(feature = "camera")]
            AnySource::V4l(s) => s.size(),
        }
    }
}

/// Explains that this build has no camera support and how to get it (the message of
/// [`SourceError::NoCameraSupport`]).
pub fn no_camera_message(path: &Path) -> String {
    SourceError::NoCameraSupport {
        path: path.to_path_buf(),
    }
    .to_string()
}

/// Checks a source spec against this build before anything is opened.
pub fn check_available(spec: &SourceSpec) -> Result<(), SourceError> {
    match spec {
        #[cfg(not(feature = "camera"))]
        SourceSpec::V4l(p) => Err(SourceError::NoCameraSupport { path: p.clone() }),
        #[cfg(not(feature = "sim"))]
        SourceSpec::Sim(_) => Err(NoSim::SOURCE.into()),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_keep_their_text_and_kind() {
        let e = SourceError::from(DirError::NoFrames {
            dir: PathBuf::from("/tmp/none"),
        });
        assert_eq!(
            e.to_string(),
            "/tmp/none holds no .png files: render some with `traxbox sim render -o /tmp/none`"
        );
        assert_eq!(e.kind(), SourceErrorKind::Fatal);
        let e = SourceError::fatal("replay: frame 3 is short");
        assert_eq!(
            (e.to_string().as_str(), e.kind()),
            ("replay: frame 3 is short", SourceErrorKind::Fatal)
        );
        let msg = no_camera_message(Path::new("/dev/video9"));
        assert!(
            msg.starts_with("source v4l:/dev/video9 needs camera support")
                && msg.ends_with(&format!("or use {}", crate::feature::NO_CAMERA_SOURCE)),
            "{msg}"
        );
    }

    #[cfg(feature = "sim")]
    #[test]
    fn sim_spec_opens_the_paced_simulator_with_its_lens() {
        let spec: SourceSpec = "sim".parse().unwrap();
        let mut camera = board_config::Camera::default();
        let mut src = AnySource::open(&spec, &camera).unwrap();
        assert_eq!(src.size(), (640, 480));
        src.calibrate(&mut camera);
        let k = camera.intrinsics.unwrap();
        let AnySource::Sim { sim, .. } = &src else {
            panic!("sim spec opened another source");
        };
        assert_eq!(k.fx, sim.scene().camera.fx);
        let t = std::time::Instant::now();
        for k in 0..3u64 {
            let f = src.next_frame().unwrap().unwrap();
            assert_eq!((f.sequence, f.timestamp_us), (k, (k * 1_000_000 + 15) / 30));
        }
        // Three frames at 30 fps: the third is due 2/30 s after the start.
        assert!(
            t.elapsed() >= std::time::Duration::from_millis(66),
            "{:?}",
            t.elapsed()
        );
        let e = AnySource::open(&"sim:disco".parse().unwrap(), &camera)
            .err()
            .unwrap();
        assert!(
            matches!(e, SourceError::Sim(SimCameraError::Scenario { .. })),
            "{e:?}"
        );
    }

    #[test]
    fn a_sim_source_without_the_feature_is_a_fatal_error_naming_it() {
        let e = SourceError::from(NoSim::SOURCE);
        assert_eq!(e.kind(), SourceErrorKind::Fatal);
        assert!(
            e.to_string()
                .starts_with("this traxbox was built without the simulator: `--source sim`"),
            "{e}"
        );
        #[cfg(not(feature = "sim"))]
        for spec in ["sim", "sim:direct_spot"] {
            let spec: SourceSpec = spec.parse().unwrap();
            assert!(matches!(
                check_available(&spec),
                Err(SourceError::NoSim(NoSim::SOURCE))
            ));
            let e = AnySource::open(&spec, &board_config::Camera::default())
                .err()
                .unwrap();
            assert!(matches!(e, SourceError::NoSim(NoSim::SOURCE)), "{e:?}");
        }
    }

    #[cfg(feature = "camera")]
    #[test]
    fn source_error_kind_follows_the_camera_error() {
        use crate::capture::{BufferError, Layout};
        use crate::source::v4l::CameraError;
        let path = PathBuf::from("/dev/video7");
        let error = || std::io::Error::from_raw_os_error(19);
        let gone = SourceError::from(CameraError::Missing {
            path: path.clone(),
            what: "open",
            error: error(),
        });
        assert_eq!(gone.kind(), SourceErrorKind::Gone);
        let busy = SourceError::from(CameraError::Busy {
            path,
            what: "open",
            error: error(),
        });
        assert_eq!(busy.kind(), SourceErrorKind::Fatal);
        let skip = SourceError::from(CameraError::Buffer(BufferError::Short {
            got: 0,
            needed: 16,
            layout: Layout {
                format: board_config::PixelFormat::Grey,
                width: 4,
                height: 4,
                bytes_per_line: 0,
            },
        }));
        assert_eq!(skip.kind(), SourceErrorKind::Skip);
    }
}
