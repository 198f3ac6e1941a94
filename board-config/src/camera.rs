//! `[camera]`: the frame source, its capture format, manual controls and lens model.

use serde::{Deserialize, Serialize};
use std::fmt;

use crate::check::Checker;

/// Pixel formats the daemon can read in place (the Y plane of the buffer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PixelFormat {
    /// 8-bit grey, one byte per pixel.
    #[serde(rename = "GREY")]
    Grey,
    /// Packed YUV 4:2:2 (Y0 U Y1 V); the Y plane is every second byte.
    #[serde(rename = "YUYV")]
    Yuyv,
}

impl PixelFormat {
    /// The V4L2 fourcc code as four ASCII bytes.
    pub fn fourcc(self) -> [u8; 4] {
        match self {
            PixelFormat::Grey => *b"GREY",
            PixelFormat::Yuyv => *b"YUYV",
        }
    }

    /// Bytes per pixel in the packed buffer (1 GREY, 2 YUYV).
    pub fn bytes_per_pixel(self) -> usize {
        match self {
            PixelFormat::Grey => 1,
            PixelFormat::Yuyv => 2,
        }
    }
}

impl fmt::Display for PixelFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            PixelFormat::Grey => "GREY",
            PixelFormat::Yuyv => "YUYV",
        })
    }
}

/// `[camera]`: device, capture format, manual controls and lens model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Camera {
    /// Frame source: a V4L2 device path (`/dev/video0`, or `v4l:/dev/video0`), `sim[:SCENARIO]`
    /// for the simulator or `dir:PATH` for a directory of PNG frames. Default `/dev/video0`.
    pub device: String,
    /// Frame width in pixels (16..=8192, default 640).
    pub width: u32,
    /// Frame height in pixels (16..=8192, default 480).
    pub height: u32,
    /// Frames per second requested from the camera (1..=240, default 30).
    pub fps: u32,
    /// Pixel formats to ask for, in order of preference (default GREY then YUYV).
    pub formats: Vec<PixelFormat>,
    /// Manual controls; a missing one is left as the camera has it.
    pub controls: Controls,
    /// Horizontal field of view in degrees, used for the focal length when `intrinsics` is
    /// not given (20..=170, default 65: a common webcam).
    pub hfov_deg: f64,
    /// Calibrated pinhole intrinsics in pixels; default: from `hfov_deg`, centred.
    pub intrinsics: Option<Intrinsics>,
    /// Brown-Conrady distortion k1, k2, p1, p2, k3 (OpenCV order; default all 0).
    pub distortion: [f64; 5],
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            device: "/dev/video0".into(),
            width: 640,
            height: 480,
            fps: 30,
            formats: vec![PixelFormat::Grey, PixelFormat::Yuyv],
            controls: Controls::default(),
            hfov_deg: 65.0,
            intrinsics: None,
            distortion: [0.0; 5],
        }
    }
}

impl Camera {
    /// Whether the profile holds a calibration (`[camera.intrinsics]`), rather than the
    /// nominal pinhole from `hfov_deg`.
    pub fn is_calibrated(&self) -> bool {
        self.intrinsics.is_some()
    }

    /// The intrinsics to use: the calibrated ones, else a centred pinhole from `hfov_deg`.
    pub fn effective_intrinsics(&self) -> Intrinsics {
        if let Some(i) = self.intrinsics {
            return i;
        }
        let w = self.width as f64;
        let h = self.height as f64;
        let f = (w / 2.0) / (self.hfov_deg.to_radians() / 2.0).tan();
        Intrinsics {
            fx: f,
            fy: f,
            cx: (w - 1.0) / 2.0,
            cy: (h - 1.0) / 2.0,
        }
    }
}

/// `[camera.controls]`: manual V4L2 controls (long auto-exposure causes visible lag).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Controls {
    /// Manual exposure in units of 100 us (V4L2 `exposure_time_absolute`, 1..=10000);
    /// none leaves auto exposure on. 100 (10 ms) suits a lit room at 30 fps.
    pub exposure: Option<u32>,
    /// Manual gain in the camera's own units (0..=10000); none leaves it as it is.
    pub gain: Option<u32>,
    /// Manual focus in the camera's own units (0..=10000, V4L2 `focus_absolute`); none leaves
    /// autofocus on. Fixed focus stops the picture pumping when a hand passes.
    pub focus: Option<u32>,
}

/// Pinhole intrinsics in pixels (pixel centres at integers).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along x in pixels.
    pub fx: f64,
    /// Focal length along y in pixels.
    pub fy: f64,
    /// Principal point x in pixels.
    pub cx: f64,
    /// Principal point y in pixels.
    pub cy: f64,
}

impl Camera {
    /// Reports every out-of-range `[camera]` value to `c`, in file order.
    pub(crate) fn check(&self, c: &mut Checker) {
        self.check_capture(c);
        self.controls.check(c);
        self.check_lens(c);
    }

    /// Device, frame size, rate and pixel formats.
    fn check_capture(&self, c: &mut Checker) {
        c.check(
            "camera.device",
            &format!("{:?}", self.device),
            !self.device.trim().is_empty(),
            "a device path such as \"/dev/video0\", \"sim\" or \"dir:PATH\"",
        );
        c.range(
            "camera.width",
            self.width,
            &(16..=8192),
            "a width of 16..=8192 pixels",
        );
        c.range(
            "camera.height",
            self.height,
            &(16..=8192),
            "a height of 16..=8192 pixels",
        );
        c.check(
            "camera.width",
            &self.width.to_string(),
            self.width & 1 == 0 || !self.formats.contains(&PixelFormat::Yuyv),
            "an even width (YUYV packs pixels in pairs)",
        );
        c.range(
            "camera.fps",
            self.fps,
            &(1..=240),
            "1..=240 frames per second",
        );
        let mut distinct = self.formats.clone();
        distinct.dedup();
        c.check(
            "camera.formats",
            &format!(
                "{:?}",
                self.formats
                    .iter()
                    .map(|f| f.to_string())
                    .collect::<Vec<_>>()
            ),
            !self.formats.is_empty() && distinct.len() == self.formats.len(),
            "a non-empty list of distinct formats from \"GREY\", \"YUYV\"",
        );
    }

    /// Field of view, intrinsics and distortion.
    fn check_lens(&self, c: &mut Checker) {
        c.range(
            "camera.hfov_deg",
            self.hfov_deg,
            &(20.0..=170.0),
            "a horizontal field of view of 20..=170 degrees",
        );
        if let Some(i) = self.intrinsics {
            let (w, h) = (self.width as f64, self.height as f64);
            for (key, v) in [("fx", i.fx), ("fy", i.fy)] {
                c.check(
                    &format!("camera.intrinsics.{key}"),
                    &v.to_string(),
                    v.is_finite() && v > 1.0 && v < 100.0 * w.max(h),
                    "a focal length in pixels, about width / (2 tan(HFOV/2)) (500 for 640 px at 65 deg)",
                );
            }
            c.check(
                "camera.intrinsics.cx",
                &i.cx.to_string(),
                i.cx.is_finite() && i.cx >= 0.0 && i.cx < w,
                &format!("a principal point inside the frame: 0 <= cx < {w}"),
            );
            c.check(
                "camera.intrinsics.cy",
                &i.cy.to_string(),
                i.cy.is_finite() && i.cy >= 0.0 && i.cy < h,
                &format!("a principal point inside the frame: 0 <= cy < {h}"),
            );
        }
        for (n, d) in self.distortion.iter().enumerate() {
            c.check(
                &format!("camera.distortion[{n}]"),
                &d.to_string(),
                d.is_finite() && d.abs() <= 100.0,
                "a finite coefficient (k1, k2, p1, p2, k3 as OpenCV calibrates them)",
            );
        }
    }
}

impl Controls {
    /// Reports every out-of-range `[camera.controls]` value to `c`.
    fn check(&self, c: &mut Checker) {
        if let Some(e) = self.exposure {
            c.range(
                "camera.controls.exposure",
                e,
                &(1..=10_000),
                "1..=10000 (units of 100 us; 100 = 10 ms)",
            );
        }
        if let Some(g) = self.gain {
            c.range("camera.controls.gain", g, &(0..=10_000), "0..=10000");
        }
        if let Some(f) = self.focus {
            c.range("camera.controls.focus", f, &(0..=10_000), "0..=10000");
        }
    }
}
