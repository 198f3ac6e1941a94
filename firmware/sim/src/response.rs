//! The camera's response: sensor values in, 8-bit levels as a webcam delivers them out.
//!
//! Real webcams do not share the tracker's assumptions: their tone curve is a pure gamma
//! only sometimes (sRGB and Rec.709 have a linear toe), black sits a few levels above 0, and
//! MJPEG streams carry 8 x 8 block artefacts. The renderer applies a [`Response`] after
//! exposure and noise, so the tracker can be tested against responses it was not tuned on.

/// How sensor values (0..1, 1 = saturation) become code values (0..1).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ToneCurve {
    /// A pure power law: code = s^(1/g). Webcams are often near g = 2.2.
    Gamma(f64),
    /// IEC 61966-2-1 (sRGB): linear below 0.0031308, then a 2.4 power with an offset.
    Srgb,
    /// ITU-R BT.709 transfer function: linear toe (4.5 s) below 0.018, then a 0.45 power.
    Rec709,
}

impl ToneCurve {
    /// Code value (0..1) of sensor value `s` (clamped to 0..1).
    pub fn encode(self, s: f64) -> f64 {
        let s = s.clamp(0.0, 1.0);
        match self {
            ToneCurve::Gamma(g) => s.powf(1.0 / g.max(0.1)),
            ToneCurve::Srgb => {
                if s <= 0.003_130_8 {
                    12.92 * s
                } else {
                    1.055 * s.powf(1.0 / 2.4) - 0.055
                }
            }
            ToneCurve::Rec709 => {
                if s < 0.018 {
                    4.5 * s
                } else {
                    1.099 * s.powf(0.45) - 0.099
                }
            }
        }
    }

    /// Sensor value of code value `v` (clamped to 0..1): the inverse of [`ToneCurve::encode`].
    pub fn decode(self, v: f64) -> f64 {
        let v = v.clamp(0.0, 1.0);
        match self {
            ToneCurve::Gamma(g) => v.powf(g.max(0.1)),
            ToneCurve::Srgb => {
                if v <= 0.040_45 {
                    v / 12.92
                } else {
                    ((v + 0.055) / 1.055).powf(2.4)
                }
            }
            ToneCurve::Rec709 => {
                if v < 0.081 {
                    v / 4.5
                } else {
                    ((v + 0.099) / 1.099).powf(1.0 / 0.45)
                }
            }
        }
    }
}

/// Everything between the sensor value and the delivered byte.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Response {
    /// The tone curve.
    pub tone: ToneCurve,
    /// Level a black pixel is delivered at (0..=40; webcams often sit at 4-16).
    pub black_level: f64,
    /// Quality (1..=100) of a JPEG-like 8 x 8 DCT quantisation of the frame, as MJPEG webcams
    /// deliver; 0 = no compression artefacts.
    pub jpeg_quality: u8,
}

impl Default for Response {
    /// The simulator's reference camera: pure 2.2 gamma, black at 0, no compression.
    fn default() -> Self {
        Response {
            tone: ToneCurve::Gamma(2.2),
            black_level: 0.0,
            jpeg_quality: 0,
        }
    }
}

impl Response {
    /// The delivered level (0..=255, before rounding) of sensor value `s`.
    pub fn level(&self, s: f64) -> f64 {
        let b = self.black_level.clamp(0.0, 40.0);
        b + (255.0 - b) * self.tone.encode(s)
    }

    /// Checks the fields' ranges; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if let ToneCurve::Gamma(g) = self.tone {
            if !(g.is_finite() && (1.0..=3.5).contains(&g)) {
                return Err(format!("tone gamma {g} must be 1.0..=3.5"));
            }
        }
        if !(self.black_level.is_finite() && (0.0..=40.0).contains(&self.black_level)) {
            return Err(format!("black level {} must be 0..=40", self.black_level));
        }
        if self.jpeg_quality > 100 {
            return Err(format!(
                "JPEG quality {} must be 0 (off) or 1..=100",
                self.jpeg_quality
            ));
        }
        Ok(())
    }
}

/// The JPEG standard's luminance quantisation table (ITU-T T.81, Annex K), row major.
const LUMA_Q: [u16; 64] = [
    16, 11, 10, 16, 24, 40, 51, 61, 12, 12, 14, 19, 26, 58, 60, 55, 14, 13, 16, 24, 40, 57, 69, 56,
    14, 17, 22, 29, 51, 87, 80, 62, 18, 22, 37, 56, 68, 109, 103, 77, 24, 35, 55, 64, 81, 104, 113,
    92, 49, 64, 78, 87, 103, 121, 120, 101, 72, 92, 95, 98, 112, 100, 103, 99,
];

/// Quantises `img` (`width` x `height`, row major) in 8 x 8 DCT blocks as a JPEG encoder of
/// `quality` (1..=100) would, and decodes it again in place; partial edge blocks are padded
/// by repeating the last row and column, as encoders do.
#[allow(clippy::needless_range_loop)] // DCT index arithmetic reads best as indices
pub fn jpeg_roundtrip(img: &mut [u8], width: usize, height: usize, quality: u8) {
    if quality == 0 || width == 0 || height == 0 {
        return;
    }
    let q = quality.clamp(1, 100) as f64;
    // The IJG scaling of the reference table (integer arithmetic, as libjpeg does).
    let scale = if q < 50.0 {
        5000.0 / q
    } else {
        200.0 - 2.0 * q
    };
    let table: [f64; 64] = core::array::from_fn(|i| {
        ((LUMA_Q[i] as f64 * scale + 50.0) / 100.0)
            .floor()
            .clamp(1.0, 255.0)
    });
    let basis: [[f64; 8]; 8] = core::array::from_fn(|u| {
        let cu = if u == 0 { (0.125f64).sqrt() } else { 0.5 };
        core::array::from_fn(|x| {
            cu * ((2.0 * x as f64 + 1.0) * u as f64 * core::f64::consts::PI / 16.0).cos()
        })
    });
    let mut block = [[0.0f64; 8]; 8];
    let mut tmp = [[0.0f64; 8]; 8];
    for by in (0..height).step_by(8) {
        for bx in (0..width).step_by(8) {
            for (y, row) in block.iter_mut().enumerate() {
                let yy = (by + y).min(height - 1);
                for (x, v) in row.iter_mut().enumerate() {
                    let xx = (bx + x).min(width - 1);
                    *v = img[yy * width + xx] as f64 - 128.0;
                }
            }
            // Forward 2-D DCT, separable: rows, then columns.
            for y in 0..8 {
                for u in 0..8 {
                    tmp[y][u] = (0..8).map(|x| basis[u][x] * block[y][x]).sum();
                }
            }
            for u in 0..8 {
                for v in 0..8 {
                    let c: f64 = (0..8).map(|y| basis[v][y] * tmp[y][u]).sum();
                    let qv = table[v * 8 + u];
                    block[v][u] = (c / qv).round() * qv;
                }
            }
            // Inverse.
            for u in 0..8 {
                for y in 0..8 {
                    tmp[y][u] = (0..8).map(|v| basis[v][y] * block[v][u]).sum();
                }
            }
            for y in 0..8 {
                let yy = by + y;
                if yy >= height {
                    break;
                }
                for x in 0..8 {
                    let xx = bx + x;
                    if xx >= width {
                        break;
                    }
                    let p: f64 = (0..8).map(|u| basis[u][x] * tmp[y][u]).sum();
                    img[yy * width + xx] = (p + 128.0).round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tone_curves_invert_and_are_monotonic() {
        for tone in [
            ToneCurve::Gamma(1.8),
            ToneCurve::Gamma(2.6),
            ToneCurve::Srgb,
            ToneCurve::Rec709,
        ] {
            let mut last = -1.0;
            for i in 0..=1000 {
                let s = i as f64 / 1000.0;
                let v = tone.encode(s);
                assert!(v > last, "{tone:?} not increasing at {s}");
                last = v;
                assert!((tone.decode(v) - s).abs() < 1e-6, "{tone:?} at {s}");
            }
            assert!((tone.encode(1.0) - 1.0).abs() < 1e-3);
        }
    }

    #[test]
    fn jpeg_keeps_flat_blocks_and_bounds_the_error_on_edges() {
        let (w, h) = (20, 12);
        let mut img: Vec<u8> = (0..w * h)
            .map(|i| if i % w < 9 { 40 } else { 200 })
            .collect();
        let orig = img.clone();
        jpeg_roundtrip(&mut img, w, h, 75);
        let mut worst = 0i32;
        for (a, b) in img.iter().zip(&orig) {
            worst = worst.max((*a as i32 - *b as i32).abs());
        }
        // Ringing at the edge, but bounded; flat far columns stay put.
        assert!(worst > 0 && worst < 60, "worst {worst}");
        assert!((img[w - 1] as i32 - 200).abs() <= 3);
        let mut flat = vec![90u8; 64];
        jpeg_roundtrip(&mut flat, 8, 8, 50);
        assert!(flat.iter().all(|&v| v == 90));
    }
}
