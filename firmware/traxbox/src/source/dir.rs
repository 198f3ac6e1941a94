//! A directory of PNG frames as a [`FrameSource`]: the daemon's replay of recorded or rendered
//! frames (`--source dir:PATH`).

use std::io;
use std::path::{Path, PathBuf};
use trax_tracker::source::{Frame, FrameSource};
use trax_tracker::{GrayView, ViewError};

/// Why a frame directory cannot be read or one of its frames cannot be used. Every one stops
/// the loop: a replay that skipped frames would no longer be the recording.
///
/// The cause (an I/O or decoder error) is part of the message rather than a separate
/// [`std::error::Error::source`], so that the message names the cause on its own, in the
/// CLI's one line.
#[derive(Debug, thiserror::Error)]
pub enum DirError {
    /// The directory cannot be listed.
    #[error("cannot read frame directory {}: {error}: pass --source dir:PATH with a directory of PNG files", dir.display())]
    ReadDir {
        /// The directory given.
        dir: PathBuf,
        /// What the system said.
        error: io::Error,
    },
    /// The directory holds no `.png` file.
    #[error("{} holds no .png files: render some with `traxbox sim render -o {}`", dir.display(), dir.display())]
    NoFrames {
        /// The directory given.
        dir: PathBuf,
    },
    /// A frame file cannot be opened.
    #[error("{}: cannot open: {error}: check that it is still there and readable", file.display())]
    Open {
        /// The frame file.
        file: PathBuf,
        /// What the system said.
        error: io::Error,
    },
    /// A frame file is not a PNG the decoder can read.
    #[error("{}: is not a readable PNG ({error}): remove it from the directory", file.display())]
    NotPng {
        /// The frame file.
        file: PathBuf,
        /// What the decoder said.
        error: image::ImageError,
    },
    /// A frame has another size than the profile's camera.
    #[error("{}: is {}x{} but the frames must be {}x{}: set camera.width/height in the profile or resize the images", file.display(), got.0, got.1, want.0, want.1)]
    WrongSize {
        /// The frame file.
        file: PathBuf,
        /// Its width and height in pixels.
        got: (u32, u32),
        /// The profile's width and height in pixels.
        want: (usize, usize),
    },
    /// A frame's pixels need more bytes than the largest layout (16-bit RGBA) allows for.
    #[error("{}: has an unsupported pixel layout ({color}): save it as 8- or 16-bit grey or RGB", file.display())]
    PixelLayout {
        /// The frame file.
        file: PathBuf,
        /// The decoder's name for the layout, e.g. `Rgba32F`.
        color: String,
    },
    /// A frame's pixel data cannot be decoded.
    #[error("{}: is damaged ({error}): re-export it", file.display())]
    Damaged {
        /// The frame file.
        file: PathBuf,
        /// What the decoder said.
        error: image::ImageError,
    },
    /// The grey buffer cannot be viewed at the frame size (a size of 0 in the profile).
    #[error("{}: {error}", file.display())]
    View {
        /// The frame file.
        file: PathBuf,
        /// Why the view was refused (it names the fix).
        error: ViewError,
    },
}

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
    pub fn open(dir: &Path, width: usize, height: usize, fps: u32) -> Result<DirSource, DirError> {
        let entries = std::fs::read_dir(dir).map_err(|error| DirError::ReadDir {
            dir: dir.to_path_buf(),
            error,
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
            return Err(DirError::NoFrames {
                dir: dir.to_path_buf(),
            });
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

    fn load(&mut self, path: &Path) -> Result<(), DirError> {
        use image::ImageDecoder;
        let file = || path.to_path_buf();
        let handle = std::fs::File::open(path).map_err(|error| DirError::Open {
            file: file(),
            error,
        })?;
        let dec = image::codecs::png::PngDecoder::new(std::io::BufReader::new(handle)).map_err(
            |error| DirError::NotPng {
                file: file(),
                error,
            },
        )?;
        let (w, h) = dec.dimensions();
        if (w as usize, h as usize) != (self.width, self.height) {
            return Err(DirError::WrongSize {
                file: file(),
                got: (w, h),
                want: (self.width, self.height),
            });
        }
        let color = dec.color_type();
        let n = dec.total_bytes() as usize;
        let Some(raw) = self.raw.get_mut(..n) else {
            return Err(DirError::PixelLayout {
                file: file(),
                color: format!("{color:?}"),
            });
        };
        dec.read_image(raw).map_err(|error| DirError::Damaged {
            file: file(),
            error,
        })?;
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
    type Error = DirError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, DirError> {
        let Some(path) = self.files.get(self.next).cloned() else {
            return Ok(None);
        };
        self.load(&path)?;
        let seq = self.next as u64;
        self.next += 1;
        let view = GrayView::grey(&self.grey, self.width, self.height)
            .map_err(|error| DirError::View { file: path, error })?;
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
            matches!(
                e,
                DirError::WrongSize {
                    got: (10, 4),
                    want: (8, 4),
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .contains("a.png: is 10x4 but the frames must be 8x4"),
            "{e}"
        );
        src.next = 1;
        let e = src.next_frame().err().unwrap();
        assert!(matches!(e, DirError::NotPng { .. }), "{e:?}");
        assert!(
            e.to_string().contains("b.png: is not a readable PNG"),
            "{e}"
        );
        let e = DirSource::open(&d.join("none"), 8, 4, 30).err().unwrap();
        assert!(e.to_string().contains("cannot read frame directory"), "{e}");
        let empty = tmpdir("empty");
        let e = DirSource::open(&empty, 8, 4, 30).err().unwrap();
        assert_eq!(
            e.to_string(),
            format!(
                "{} holds no .png files: render some with `traxbox sim render -o {}`",
                empty.display(),
                empty.display()
            )
        );
    }
}
