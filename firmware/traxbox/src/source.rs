//! Frame sources for the daemon: the simulator, a PNG directory and (with `camera`) V4L2.
//!
//! All of them yield [`Frame`]s through [`FrameSource`] with one error type, [`SourceError`],
//! whose kind tells the loop whether to carry on (a skipped frame, a camera that went away)
//! or to stop with the message.

use crate::spec::SourceSpec;
use std::fmt;
use std::path::{Path, PathBuf};
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::GrayView;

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

/// A source error with its cause and fix.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SourceError {
    /// What the loop should do.
    pub kind: SourceErrorKind,
    /// One line: cause and fix.
    pub message: String,
}

impl SourceError {
    /// A fatal error with this message.
    pub fn fatal(message: impl Into<String>) -> SourceError {
        SourceError {
            kind: SourceErrorKind::Fatal,
            message: message.into(),
        }
    }
}

impl fmt::Display for SourceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for SourceError {}

/// A directory of PNG frames, read in file-name order; each is decoded and turned grey into
/// buffers allocated at start-up.
pub struct DirSource {
    files: Vec<PathBuf>,
    next: usize,
    width: usize,
    height: usize,
    fps: u32,
    raw: Vec<u8>,
    grey: Vec<u8>,
}

impl DirSource {
    /// Lists the PNGs in `dir`; every frame must be `width` x `height`. `fps` only sets the
    /// timestamps (frames are read as fast as the loop takes them).
    pub fn open(
        dir: &Path,
        width: usize,
        height: usize,
        fps: u32,
    ) -> Result<DirSource, SourceError> {
        let entries = std::fs::read_dir(dir).map_err(|e| {
            SourceError::fatal(format!(
                "cannot read frame directory {}: {e}: pass --source dir:PATH with a directory of PNG files",
                dir.display()
            ))
        })?;
        let mut files: Vec<PathBuf> = entries
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.extension()
                    .and_then(|x| x.to_str())
                    .is_some_and(|x| x.eq_ignore_ascii_case("png"))
            })
            .collect();
        files.sort();
        if files.is_empty() {
            return Err(SourceError::fatal(format!(
                "{} holds no .png files: render some with `traxbox sim render -o {}`",
                dir.display(),
                dir.display()
            )));
        }
        // The largest PNG layout the decoder may hand back: 16-bit RGBA.
        Ok(DirSource {
            files,
            next: 0,
            width,
            height,
            fps: fps.max(1),
            raw: vec![0; width * height * 8],
            grey: vec![0; width * height],
        })
    }

    /// Number of frames in the directory.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// Whether the directory holds no frames (never true for an opened source).
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    fn load(&mut self, path: &Path) -> Result<(), SourceError> {
        use image::ImageDecoder;
        let bad = |why: String| SourceError {
            kind: SourceErrorKind::Fatal,
            message: format!("{}: {why}", path.display()),
        };
        let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot open: {e}")))?;
        let dec =
            image::codecs::png::PngDecoder::new(std::io::BufReader::new(file)).map_err(|e| {
                bad(format!(
                    "is not a readable PNG ({e}): remove it from the directory"
                ))
            })?;
        let (w, h) = dec.dimensions();
        if (w as usize, h as usize) != (self.width, self.height) {
            return Err(bad(format!(
                "is {w}x{h} but the frames must be {}x{}: set camera.width/height in the profile or resize the images",
                self.width, self.height
            )));
        }
        let color = dec.color_type();
        let n = dec.total_bytes() as usize;
        let Some(raw) = self.raw.get_mut(..n) else {
            return Err(bad(format!("has an unsupported pixel layout ({color:?})")));
        };
        dec.read_image(raw)
            .map_err(|e| bad(format!("is damaged ({e}): re-export it")))?;
        let bpp = color.bytes_per_pixel() as usize;
        let channels = color.channel_count() as usize;
        let wide = bpp / channels.max(1) == 2;
        for (i, out) in self.grey.iter_mut().enumerate() {
            let px = &raw[i * bpp..(i + 1) * bpp];
            // High byte of 16-bit samples (PNG stores them big-endian).
            let s = |c: usize| px[if wide { 2 * c } else { c }] as u32;
            *out = if channels >= 3 {
                // BT.601 luma, as a camera's Y plane would hold it.
                ((299 * s(0) + 587 * s(1) + 114 * s(2) + 500) / 1000) as u8
            } else {
                s(0) as u8
            };
        }
        Ok(())
    }
}

impl FrameSource for DirSource {
    type Error = SourceError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SourceError> {
        let Some(path) = self.files.get(self.next).cloned() else {
            return Ok(None);
        };
        self.load(&path)?;
        let seq = self.next as u64;
        self.next += 1;
        let view = GrayView::grey(&self.grey, self.width, self.height)
            .map_err(|e| SourceError::fatal(format!("{}: {e}", path.display())))?;
        Ok(Some(Frame {
            view,
            timestamp_us: seq * 1_000_000 / self.fps as u64,
            sequence: seq,
        }))
    }

    fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
}

/// The simulator as a daemon source: the default board scene of a scenario (3 board tags,
/// the start tag, 12 track tags), with one track tag pushed slowly to and fro so that the
/// stream changes as it would while a player moves a piece.
pub struct SimFrames {
    inner: trax_sim::SimSource,
    /// When set, frames are handed out no faster than the frame rate, as a camera would.
    pace: Option<std::time::Instant>,
}

/// Frames of the scripted move: the last track tag travels 120 mm and back in this many.
const SIM_SWEEP_FRAMES: u64 = 240;

impl SimFrames {
    /// Opens `scenario` (default `indirect`) at `fps` with a fixed noise seed.
    pub fn open(scenario: Option<&str>, fps: u32, seed: u64) -> Result<SimFrames, SourceError> {
        let sc = match scenario {
            None => trax_sim::Scenario::Indirect,
            Some(name) => trax_sim::Scenario::from_name(name)
                .map_err(|e| SourceError::fatal(format!("--source sim:{name}: {e}")))?,
        };
        let scene = trax_sim::Scene::board_default(sc);
        let start = scene.tags.last().map(|t| t.x_mm).unwrap_or(0.0);
        let script: trax_sim::source::Script = Box::new(move |k, scene: &mut trax_sim::Scene| {
            let phase = (k % SIM_SWEEP_FRAMES) as f64 / SIM_SWEEP_FRAMES as f64;
            let offset = 120.0 * (1.0 - (2.0 * phase - 1.0).abs());
            if let Some(t) = scene.tags.last_mut() {
                t.x_mm = start + offset - 60.0;
            }
        });
        let inner = trax_sim::SimSource::new(scene, seed)
            .and_then(|s| s.with_fps(fps as f64))
            .map_err(|e| SourceError::fatal(format!("simulator: {e}")))?
            .with_script(script);
        Ok(SimFrames { inner, pace: None })
    }
}

impl SimFrames {
    /// Hands frames out at the frame rate from now on, as a camera would (the daemon's
    /// `--source sim` does this; tests that want speed do not).
    pub fn paced(mut self) -> SimFrames {
        self.pace = Some(std::time::Instant::now());
        self
    }

    /// The simulator underneath (its scene and the ground truth of the last frame).
    pub fn sim(&self) -> &trax_sim::SimSource {
        &self.inner
    }

    /// Writes the virtual camera's exact calibration into `camera` unless it already has
    /// measured intrinsics (a real camera is calibrated; the simulator knows its lens).
    pub fn calibrate(&self, camera: &mut board_config::Camera) {
        if camera.intrinsics.is_some() {
            return;
        }
        let c = &self.inner.scene().camera;
        camera.intrinsics = Some(board_config::Intrinsics {
            fx: c.fx,
            fy: c.fy,
            cx: c.cx,
            cy: c.cy,
        });
        camera.distortion = c.dist;
    }

    /// The simulator underneath, to change the scene between frames.
    pub fn sim_mut(&mut self) -> &mut trax_sim::SimSource {
        &mut self.inner
    }
}

impl FrameSource for SimFrames {
    type Error = SourceError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SourceError> {
        if let Some(start) = self.pace {
            let due = std::time::Duration::from_secs_f64(
                self.inner.next_index() as f64 / self.inner.fps(),
            );
            if let Some(wait) = due.checked_sub(start.elapsed()) {
                std::thread::sleep(wait);
            }
        }
        self.inner
            .next_frame()
            .map_err(|e| SourceError::fatal(format!("simulator: {e}")))
    }

    fn size(&self) -> (usize, usize) {
        self.inner.size()
    }
}

impl AnySource {
    /// For the simulator, fills in its exact lens calibration (see [`SimFrames::calibrate`]).
    pub fn calibrate(&self, camera: &mut board_config::Camera) {
        if let AnySource::Sim(s) = self {
            s.calibrate(camera);
        }
    }
}

/// Any of the daemon's sources, chosen at run time from a [`SourceSpec`].
pub enum AnySource {
    /// The simulator (boxed: its renderer state is large).
    Sim(Box<SimFrames>),
    /// A PNG directory.
    Dir(DirSource),
    /// A V4L2 camera.
    #[cfg(feature = "camera")]
    V4l(crate::camera::V4lSource),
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
            SourceSpec::Sim(name) => Ok(AnySource::Sim(Box::new(
                SimFrames::open(name.as_deref(), camera.fps, 1)?.paced(),
            ))),
            SourceSpec::Dir(dir) => Ok(AnySource::Dir(DirSource::open(dir, w, h, camera.fps)?)),
            #[cfg(feature = "camera")]
            SourceSpec::V4l(path) => Ok(AnySource::V4l(crate::camera::V4lSource::open(
                crate::camera::CameraRequest {
                    path: path.clone(),
                    size: (camera.width, camera.height),
                    fps: camera.fps,
                    formats: camera.formats.clone(),
                    controls: camera.controls,
                },
            )?)),
            #[cfg(not(feature = "camera"))]
            SourceSpec::V4l(p) => Err(SourceError::fatal(no_camera_message(p))),
        }
    }
}

impl FrameSource for AnySource {
    type Error = SourceError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SourceError> {
        match self {
            AnySource::Sim(s) => s.next_frame(),
            AnySource::Dir(s) => s.next_frame(),
            #[cfg(feature = "camera")]
            AnySource::V4l(s) => s.next_frame(),
        }
    }

    fn size(&self) -> (usize, usize) {
        match self {
            AnySource::Sim(s) => s.size(),
            AnySource::Dir(s) => s.size(),
            #[cfg(feature = "camera")]
            AnySource::V4l(s) => s.size(),
        }
    }
}

/// Explains that this build has no camera support and how to get it.
pub fn no_camera_message(path: &Path) -> String {
    format!(
        "source v4l:{} needs camera support, which this build of traxbox lacks: rebuild with `cargo build --release -p traxbox --features camera` (needs libclang-dev: `sudo apt-get install libclang-dev`), or use --source sim",
        path.display()
    )
}

/// Checks a source spec against this build before anything is opened.
pub fn check_available(spec: &SourceSpec) -> Result<(), SourceError> {
    match spec {
        #[cfg(not(feature = "camera"))]
        SourceSpec::V4l(p) => Err(SourceError::fatal(no_camera_message(p))),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmpdir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("traxbox-src-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn dir_source_reads_grey_and_rgb_pngs_in_order() {
        let d = tmpdir("ok");
        let mut g = image::GrayImage::new(8, 4);
        g.put_pixel(3, 2, image::Luma([77]));
        g.save(d.join("0001.png")).unwrap();
        let mut c = image::RgbImage::new(8, 4);
        c.put_pixel(1, 1, image::Rgb([255, 0, 0]));
        c.put_pixel(2, 1, image::Rgb([255, 255, 255]));
        c.save(d.join("0002.png")).unwrap();
        std::fs::write(d.join("notes.txt"), "not a frame").unwrap();
        let mut src = DirSource::open(&d, 8, 4, 30).unwrap();
        assert_eq!(src.len(), 2);
        let f = src.next_frame().unwrap().unwrap();
        assert_eq!((f.view.get(3, 2), f.view.get(0, 0), f.sequence), (77, 0, 0));
        let f = src.next_frame().unwrap().unwrap();
        // 0.299 * 255 = 76.2 -> 76
        assert_eq!((f.view.get(1, 1), f.view.get(2, 1)), (76, 255));
        assert_eq!(f.timestamp_us, 33_333);
        assert!(src.next_frame().unwrap().is_none());
    }

    #[test]
    fn wrong_size_and_non_image_are_named() {
        let d = tmpdir("bad");
        image::GrayImage::new(10, 4).save(d.join("a.png")).unwrap();
        std::fs::write(d.join("b.png"), "not a png").unwrap();
        let mut src = DirSource::open(&d, 8, 4, 30).unwrap();
        let e = src.next_frame().err().unwrap();
        assert!(
            e.message
                .contains("a.png: is 10x4 but the frames must be 8x4"),
            "{e}"
        );
        src.next = 1;
        let e = src.next_frame().err().unwrap();
        assert!(e.message.contains("b.png: is not a readable PNG"), "{e}");
        let e = DirSource::open(&d.join("none"), 8, 4, 30).err().unwrap();
        assert!(e.message.contains("cannot read frame directory"), "{e}");
    }
}
