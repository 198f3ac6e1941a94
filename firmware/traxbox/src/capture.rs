//! Camera buffers viewed as grey frames: a GREY or YUYV buffer in, its Y plane in place out.
//!
//! The V4L2 source and the tests share this one conversion path, so recorded buffers exercise
//! exactly what a camera's buffers go through. Nothing is copied: a YUYV frame is read with a
//! pixel step of 2, and padded rows with the driver's bytes-per-line.

use board_config::PixelFormat;
use trax_tracker::{GrayView, ViewError};

/// Why a camera buffer cannot be viewed as the negotiated frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BufferError {
    /// The driver filled fewer bytes than a frame of the layout needs.
    #[error(
        "camera delivered a {got} byte buffer but {}x{} {} with {} bytes per line needs {needed}: \
         the frame is incomplete (a loose USB cable or too little USB bandwidth; try a lower fps)",
        layout.width, layout.height, layout.format, layout.stride()
    )]
    Short {
        /// Bytes the driver filled.
        got: usize,
        /// Bytes a frame needs ([`Layout::frame_bytes`]).
        needed: usize,
        /// The negotiated layout.
        layout: Layout,
    },
    /// The layout itself cannot be viewed (a size or stride the tracker's view refuses).
    #[error("camera format cannot be read: {0}")]
    Unreadable(ViewError),
}

/// The layout of a negotiated capture format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Pixel format granted by the driver.
    pub format: PixelFormat,
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Bytes from one row to the next (the driver's `bytesperline`; 0 means packed).
    pub bytes_per_line: usize,
}

impl Layout {
    /// The row stride actually used: `bytes_per_line`, or the packed row when the driver said 0.
    pub fn stride(&self) -> usize {
        if self.bytes_per_line == 0 {
            self.width * self.format.bytes_per_pixel()
        } else {
            self.bytes_per_line
        }
    }

    /// Bytes a complete frame occupies (the last row need not be padded).
    pub fn frame_bytes(&self) -> usize {
        self.stride() * self.height.saturating_sub(1) + self.width * self.format.bytes_per_pixel()
    }

    /// Views `buf` (the bytes the driver says it filled) as the frame's Y plane, in place.
    pub fn view<'a>(&self, buf: &'a [u8]) -> Result<GrayView<'a>, BufferError> {
        let needed = self.frame_bytes();
        if buf.len() < needed {
            return Err(BufferError::Short {
                got: buf.len(),
                needed,
                layout: *self,
            });
        }
        GrayView::new(
            buf,
            self.width,
            self.height,
            self.stride(),
            self.format.bytes_per_pixel(),
        )
        .map_err(BufferError::Unreadable)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recorded-style YUYV frame: Y ramps by position, chroma bytes constant 0x80.
    fn yuyv_frame(w: usize, h: usize, pad: usize) -> Vec<u8> {
        let stride = w * 2 + pad;
        let mut buf = vec![0xEEu8; stride * h];
        for y in 0..h {
            for x in 0..w {
                buf[y * stride + 2 * x] = ((x * 3 + y * 7) % 256) as u8;
                buf[y * stride + 2 * x + 1] = 0x80;
            }
        }
        buf
    }

    #[test]
    fn yuyv_with_padding_reads_luma_in_place() {
        let (w, h) = (640, 480);
        let buf = yuyv_frame(w, h, 64);
        let layout = Layout {
            format: PixelFormat::Yuyv,
            width: w,
            height: h,
            bytes_per_line: w * 2 + 64,
        };
        let v = layout.view(&buf).unwrap();
        assert_eq!(
            (v.width(), v.height(), v.stride(), v.step()),
            (640, 480, 1344, 2)
        );
        for &(x, y) in &[(0, 0), (639, 0), (0, 479), (321, 200), (639, 479)] {
            assert_eq!(
                v.get(x, y),
                ((x * 3 + y * 7) % 256) as u8,
                "pixel ({x},{y})"
            );
        }
        // In place: the view's first row starts at the buffer's first byte.
        assert_eq!(v.row(0).as_ptr(), buf.as_ptr());
    }

    #[test]
    fn grey_packed_and_zero_bytes_per_line() {
        let (w, h) = (320, 240);
        let buf: Vec<u8> = (0..w * h).map(|i| (i % 251) as u8).collect();
        let layout = Layout {
            format: PixelFormat::Grey,
            width: w,
            height: h,
            bytes_per_line: 0,
        };
        let v = layout.view(&buf).unwrap();
        assert_eq!((v.stride(), v.step()), (320, 1));
        assert_eq!(v.get(17, 9), ((9 * 320 + 17) % 251) as u8);
    }

    #[test]
    fn short_buffer_is_a_clear_error() {
        let layout = Layout {
            format: PixelFormat::Yuyv,
            width: 640,
            height: 480,
            bytes_per_line: 1280,
        };
        let buf = vec![0u8; 1280 * 479];
        let e = layout.view(&buf).unwrap_err();
        assert_eq!(
            e,
            BufferError::Short {
                got: 613_120,
                needed: 614_400,
                layout
            }
        );
        assert_eq!(
            e.to_string(),
            "camera delivered a 613120 byte buffer but 640x480 YUYV with 1280 bytes per line needs 614400: \
             the frame is incomplete (a loose USB cable or too little USB bandwidth; try a lower fps)"
        );
    }
}
