//! Borrowed grey views: the Y plane of a camera buffer, read in place without a copy.
//!
//! A V4L2 GREY buffer has one byte per pixel; a YUYV buffer interleaves luma and chroma, so
//! its Y plane is every second byte (`step = 2`). Rows may be padded (`stride >= width * step`).

/// Why a buffer cannot be viewed as a grey frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ViewError {
    /// Width or height is zero or above [`MAX_SIDE`].
    BadSize {
        /// Requested width in pixels.
        width: usize,
        /// Requested height in pixels.
        height: usize,
    },
    /// The pixel step is not 1 (GREY) or 2 (YUYV).
    BadStep(usize),
    /// The stride is shorter than one row of pixels.
    StrideTooShort {
        /// Given stride in bytes.
        stride: usize,
        /// Smallest stride that holds a row (`width * step`).
        needed: usize,
    },
    /// The buffer is shorter than `stride * (height - 1) + width * step` bytes.
    BufferTooShort {
        /// Given buffer length in bytes.
        len: usize,
        /// Bytes the frame needs.
        needed: usize,
    },
}

impl core::fmt::Display for ViewError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            ViewError::BadSize { width, height } => write!(
                f,
                "frame size {width}x{height} is not usable: each side must be 1..={MAX_SIDE} pixels"
            ),
            ViewError::BadStep(s) => write!(
                f,
                "pixel step {s} is not supported: use 1 for GREY or 2 for YUYV buffers"
            ),
            ViewError::StrideTooShort { stride, needed } => write!(
                f,
                "row stride {stride} bytes is shorter than one row ({needed} bytes): pass the buffer's bytes-per-line"
            ),
            ViewError::BufferTooShort { len, needed } => write!(
                f,
                "frame buffer has {len} bytes but the size and stride need {needed}: check the negotiated format"
            ),
        }
    }
}

impl core::error::Error for ViewError {}

/// Largest width or height a view may have; keeps every pixel index and fixed-point sum in range.
pub const MAX_SIDE: usize = 8192;

/// A borrowed 8-bit luminance image: `data[y * stride + x * step]` is pixel (x, y).
#[derive(Debug, Clone, Copy)]
pub struct GrayView<'a> {
    data: &'a [u8],
    width: usize,
    height: usize,
    stride: usize,
    step: usize,
}

impl<'a> GrayView<'a> {
    /// Views `data` as a `width` x `height` frame; checks every size so accessors never panic.
    pub fn new(
        data: &'a [u8],
        width: usize,
        height: usize,
        stride: usize,
        step: usize,
    ) -> Result<Self, ViewError> {
        if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
            return Err(ViewError::BadSize { width, height });
        }
        if step != 1 && step != 2 {
            return Err(ViewError::BadStep(step));
        }
        let row = width * step;
        if stride < row {
            return Err(ViewError::StrideTooShort {
                stride,
                needed: row,
            });
        }
        let needed = stride * (height - 1) + row;
        if data.len() < needed {
            return Err(ViewError::BufferTooShort {
                len: data.len(),
                needed,
            });
        }
        Ok(GrayView {
            data,
            width,
            height,
            stride,
            step,
        })
    }

    /// A tightly packed GREY frame (`stride = width`, `step = 1`).
    pub fn grey(data: &'a [u8], width: usize, height: usize) -> Result<Self, ViewError> {
        Self::new(data, width, height, width, 1)
    }

    /// The Y plane of a packed YUYV frame (`stride = 2 * width`, `step = 2`).
    pub fn yuyv(data: &'a [u8], width: usize, height: usize) -> Result<Self, ViewError> {
        Self::new(data, width, height, width * 2, 2)
    }

    /// Width in pixels.
    #[inline]
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    #[inline]
    pub fn height(&self) -> usize {
        self.height
    }

    /// Bytes from one row to the next.
    #[inline]
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// Bytes from one pixel to the next within a row (1 GREY, 2 YUYV).
    #[inline]
    pub fn step(&self) -> usize {
        self.step
    }

    /// Pixel (x, y); coordinates outside the frame are clamped to the nearest edge pixel.
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> u8 {
        let x = x.min(self.width - 1);
        let y = y.min(self.height - 1);
        self.data[y * self.stride + x * self.step]
    }

    /// The bytes, the row stride and the pixel step, for stages that walk the buffer
    /// themselves (pixel (x, y) is at `y * stride + x * step`).
    #[inline]
    pub fn raw(&self) -> (&'a [u8], usize, usize) {
        (self.data, self.stride, self.step)
    }

    /// Pixels (x0, y0), (x0 + 1, y0), (x0, y0 + 1), (x0 + 1, y0 + 1), clamped to the frame:
    /// the four neighbours of a bilinear sample, read with one bounds check inside the frame.
    #[inline]
    pub fn quad(&self, x0: usize, y0: usize) -> [u8; 4] {
        if x0 + 1 < self.width && y0 + 1 < self.height {
            let i = y0 * self.stride + x0 * self.step;
            if let Some(b) = self.data.get(i..=i + self.stride + self.step) {
                return [
                    b[0],
                    b[self.step],
                    b[self.stride],
                    b[self.stride + self.step],
                ];
            }
        }
        [
            self.get(x0, y0),
            self.get(x0 + 1, y0),
            self.get(x0, y0 + 1),
            self.get(x0 + 1, y0 + 1),
        ]
    }

    /// Row `y` as the raw bytes it spans (pixel x at index `x * step`); `y` is clamped.
    #[inline]
    pub fn row(&self, y: usize) -> &'a [u8] {
        let y = y.min(self.height - 1);
        let start = y * self.stride;
        &self.data[start..start + (self.width - 1) * self.step + 1]
    }

    /// Bilinear sample at (x, y) in pixel coordinates (pixel centres at integers), clamped.
    pub fn sample(&self, x: f32, y: f32) -> f32 {
        let xf = x.clamp(0.0, (self.width - 1) as f32);
        let yf = y.clamp(0.0, (self.height - 1) as f32);
        let x0 = xf as usize;
        let y0 = yf as usize;
        let ax = xf - x0 as f32;
        let ay = yf - y0 as f32;
        let [p00, p10, p01, p11] = self.quad(x0, y0).map(f32::from);
        let top = p00 + (p10 - p00) * ax;
        let bot = p01 + (p11 - p01) * ax;
        top + (bot - top) * ay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yuyv_view_reads_luma_only() {
        let buf = [10u8, 200, 20, 201, 30, 202, 40, 203];
        let v = GrayView::yuyv(&buf, 2, 2).unwrap();
        assert_eq!(
            [v.get(0, 0), v.get(1, 0), v.get(0, 1), v.get(1, 1)],
            [10, 20, 30, 40]
        );
    }

    #[test]
    fn short_buffer_and_stride_are_errors() {
        let buf = [0u8; 10];
        assert_eq!(
            GrayView::grey(&buf, 4, 3).unwrap_err(),
            ViewError::BufferTooShort {
                len: 10,
                needed: 12
            }
        );
        assert_eq!(
            GrayView::new(&buf, 4, 2, 3, 1).unwrap_err(),
            ViewError::StrideTooShort {
                stride: 3,
                needed: 4
            }
        );
        assert_eq!(
            GrayView::new(&buf, 2, 2, 2, 3).unwrap_err(),
            ViewError::BadStep(3)
        );
        assert!(matches!(
            GrayView::grey(&buf, 0, 2),
            Err(ViewError::BadSize { .. })
        ));
    }
}
