//! Calibration on views that the project's simulator did not render.
//!
//! The renderer here is written from docs/tag-spec.md and the OpenCV lens model alone, sharing no
//! code with `trax_sim`: per pixel it supersamples a 3 x 3 grid (rays undistorted by fixed-point
//! iteration at every pixel corner and interpolated between them), meets the sheet's plane, paints the tag there (outer square, data
//! window, 3 x 3 cells, slot) and encodes the light with an sRGB tone curve plus a little
//! noise. Only the sheet's layout (where each tag is, which ID) and the dictionary's bits are
//! taken from the project, as a printed sheet would give them.

use traxbox::calib::{calibrate_images, GreyImage, Layout, LayoutTag};

/// A camera as this file models it (OpenCV's five coefficients).
#[derive(Clone, Copy)]
struct Lens {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    k: [f64; 5],
}

impl Lens {
    /// Normalised ray of pixel (u, v): inverts the distortion by fixed-point iteration.
    fn ray(&self, u: f64, v: f64) -> [f64; 2] {
        let (xd, yd) = ((u - self.cx) / self.fx, (v - self.cy) / self.fy);
        let [k1, k2, p1, p2, k3] = self.k;
        let (mut x, mut y) = (xd, yd);
        for _ in 0..30 {
            let r2 = x * x + y * y;
            let radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
            let dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
            let dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
            x = (xd - dx) / radial;
            y = (yd - dy) / radial;
        }
        [x, y]
    }
}

/// Where the sheet is: sheet point (x, y, 0) mm maps to `r * p + t` in the camera frame.
struct View {
    r: [[f64; 3]; 3],
    t: [f64; 3],
}

fn rot_x(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

fn rot_y(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn rot_z(a: f64) -> [[f64; 3]; 3] {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

fn mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

/// The printed sheet: tags with their local frames, binned for look-up.
/// One printed tag: its layout entry, centre, unit x and "up" axes on the sheet, side (mm)
/// and code bits.
type PrintedTag = (LayoutTag, [f64; 2], [f64; 2], [f64; 2], f64, u16);

struct Sheet {
    tags: Vec<PrintedTag>,
    centre: [f64; 2],
    /// Tags by 25 mm bin of the sheet plane (each in every bin its box touches).
    bins: std::collections::HashMap<(i64, i64), Vec<usize>>,
}

const BIN_MM: f64 = 25.0;

impl Sheet {
    fn new(layout: &Layout) -> Sheet {
        let tags: Vec<_> = layout
            .tags
            .iter()
            .map(|t| {
                let c = t.corners_mm;
                let centre = trax_model::tag::centre(&c);
                let side = ((c[1][0] - c[0][0]).hypot(c[1][1] - c[0][1])
                    + (c[0][0] - c[3][0]).hypot(c[0][1] - c[3][1]))
                    / 2.0;
                // x toward TR from TL, "up" (toward the slot) from BL to TL.
                let ex = [(c[1][0] - c[0][0]) / side, (c[1][1] - c[0][1]) / side];
                let ey = [(c[0][0] - c[3][0]) / side, (c[0][1] - c[3][1]) / side];
                let code = trax_tracker::code::code_of(t.id).expect("layout ID in the dictionary");
                (*t, centre, ex, ey, side, code)
            })
            .collect();
        let n = tags.len() as f64;
        let centre = [
            tags.iter().map(|t| t.1[0]).sum::<f64>() / n,
            tags.iter().map(|t| t.1[1]).sum::<f64>() / n,
        ];
        let mut bins: std::collections::HashMap<(i64, i64), Vec<usize>> = Default::default();
        for (i, t) in tags.iter().enumerate() {
            let c = t.0.corners_mm;
            let (x0, x1) = (
                c.iter().map(|p| p[0]).fold(f64::MAX, f64::min),
                c.iter().map(|p| p[0]).fold(f64::MIN, f64::max),
            );
            let (y0, y1) = (
                c.iter().map(|p| p[1]).fold(f64::MAX, f64::min),
                c.iter().map(|p| p[1]).fold(f64::MIN, f64::max),
            );
            for bx in (x0 / BIN_MM).floor() as i64..=(x1 / BIN_MM).floor() as i64 {
                for by in (y0 / BIN_MM).floor() as i64..=(y1 / BIN_MM).floor() as i64 {
                    bins.entry((bx, by)).or_default().push(i);
                }
            }
        }
        Sheet { tags, centre, bins }
    }

    /// Reflectance at sheet point (x, y) mm: ink 0.05, paper 0.85 (docs/tag-spec.md geometry).
    fn albedo(&self, x: f64, y: f64) -> f64 {
        const INK: f64 = 0.05;
        const PAPER: f64 = 0.85;
        let bin = ((x / BIN_MM).floor() as i64, (y / BIN_MM).floor() as i64);
        let Some(near) = self.bins.get(&bin) else {
            return PAPER;
        };
        for &i in near {
            let (_, c, ex, ey, side, code) = &self.tags[i];
            let (dx, dy) = (x - c[0], y - c[1]);
            let u = (dx * ex[0] + dy * ex[1]) / side;
            let w = (dx * ey[0] + dy * ey[1]) / side;
            if u.abs() > 0.5 || w.abs() > 0.5 {
                continue;
            }
            // Slot: |x| <= 9, 19 <= y <= 21 of 50.
            if u.abs() <= 0.18 && (0.38..=0.42).contains(&w) {
                return PAPER;
            }
            if u.abs() > 0.3 || w.abs() > 0.3 {
                return INK;
            }
            let col = (((u + 0.3) / 0.2).floor() as usize).min(2);
            let row = (((0.3 - w) / 0.2).floor() as usize).min(2);
            return if code >> (3 * row + col) & 1 == 1 {
                INK
            } else {
                PAPER
            };
        }
        PAPER
    }
}

fn srgb(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    if s <= 0.003_130_8 {
        12.92 * s
    } else {
        1.055 * s.powf(1.0 / 2.4) - 0.055
    }
}

/// Rays at every pixel corner (u - 0.5, v - 0.5), (w + 1) x (h + 1), for one lens.
fn ray_grid(lens: &Lens, w: usize, h: usize) -> Vec<[f64; 2]> {
    let mut g = Vec::with_capacity((w + 1) * (h + 1));
    for j in 0..=h {
        for i in 0..=w {
            g.push(lens.ray(i as f64 - 0.5, j as f64 - 0.5));
        }
    }
    g
}

fn render(rays: &[[f64; 2]], sheet: &Sheet, view: &View, seed: u64) -> Vec<u8> {
    let (w, h) = (640usize, 480usize);
    let mut out = vec![0u8; w * h];
    let mut state = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
    let mut noise = || {
        // Sum of four uniforms: roughly normal, sigma about 1.
        let mut s = 0.0;
        for _ in 0..4 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            s += (state >> 11) as f64 / (1u64 << 53) as f64;
        }
        (s - 2.0) * 1.7
    };
    let r = &view.r;
    // Plane normal and offset in the camera frame: n . X = d.
    let n = [r[0][2], r[1][2], r[2][2]];
    let d = n[0] * view.t[0] + n[1] * view.t[1] + n[2] * view.t[2];
    for v in 0..h {
        for u in 0..w {
            let mut acc = 0.0;
            let g = |i: usize, j: usize| rays[j * (w + 1) + i];
            let (a, b, c, e) = (g(u, v), g(u + 1, v), g(u, v + 1), g(u + 1, v + 1));
            for sy in 0..3 {
                for sx in 0..3 {
                    // Sample points at 1/6, 1/2, 5/6 across the pixel, rays interpolated
                    // between the pixel's corners.
                    let (fu, fv) = ((2 * sx + 1) as f64 / 6.0, (2 * sy + 1) as f64 / 6.0);
                    let lerp = |k: usize| {
                        let top = a[k] + (b[k] - a[k]) * fu;
                        let bot = c[k] + (e[k] - c[k]) * fu;
                        top + (bot - top) * fv
                    };
                    let (x, y) = (lerp(0), lerp(1));
                    let den = n[0] * x + n[1] * y + n[2];
                    let s = d / den;
                    let p = [s * x - view.t[0], s * y - view.t[1], s - view.t[2]];
                    // Back to sheet coordinates: R^T p.
                    let sx_mm = r[0][0] * p[0] + r[1][0] * p[1] + r[2][0] * p[2];
                    let sy_mm = r[0][1] * p[0] + r[1][1] * p[1] + r[2][1] * p[2];
                    acc += sheet.albedo(sx_mm, sy_mm);
                }
            }
            let lin = 0.9 * acc / 9.0;
            let level = 255.0 * srgb(lin) + noise();
            out[v * w + u] = level.round().clamp(0.0, 255.0) as u8;
        }
    }
    out
}

/// Views looking at the sheet's centre from 260-380 mm, tilted 15-45 degrees in turning
/// directions, the sheet turned and shifted so its tags cover the frame over the set.
fn views(sheet: &Sheet, n: usize) -> Vec<View> {
    (0..n)
        .map(|k| {
            let a = k as f64 / n as f64 * std::f64::consts::TAU;
            let tilt = (15.0 + 30.0 * ((k * 7 % n) as f64 / n as f64)).to_radians();
            let spin = (k as f64 * 37.0).to_radians();
            let r = mul(
                &mul(&rot_x(tilt * a.cos()), &rot_y(tilt * a.sin())),
                &rot_z(spin),
            );
            let dist = 260.0 + 120.0 * ((k * 5 % n) as f64 / n as f64);
            // Sheet centre placed ahead of the camera, off axis by up to 60 mm.
            let off = [60.0 * (2.3 * a).cos(), 45.0 * (1.7 * a).sin()];
            let c = sheet.centre;
            let rc = [
                r[0][0] * c[0] + r[0][1] * c[1],
                r[1][0] * c[0] + r[1][1] * c[1],
                r[2][0] * c[0] + r[2][1] * c[1],
            ];
            View {
                r,
                t: [off[0] - rc[0], off[1] - rc[1], dist - rc[2]],
            }
        })
        .collect()
}

fn check(name: &str, lens: Lens, n: usize) {
    let sheet_def = trax_sim::calibration::CalibrationSheet::new(trax_sim::calibration::Paper::A4);
    let layout = sheet_def.layout();
    let sheet = Sheet::new(&layout);
    let rays = ray_grid(&lens, 640, 480);
    let images: Vec<GreyImage> = views(&sheet, n)
        .iter()
        .enumerate()
        .map(|(k, v)| GreyImage {
            name: format!("other-{k}"),
            width: 640,
            height: 480,
            pixels: render(&rays, &sheet, v, 1000 + k as u64),
        })
        .collect();
    let cal = calibrate_images(&images, &layout, Vec::new())
        .unwrap_or_else(|e| panic!("{name}: calibration refused: {e}"));
    let l = cal.lens;
    let msg = format!(
        "{name}: fx {:.2} ({:+.3} %) fy {:.2} ({:+.3} %) cx {:+.2} px cy {:+.2} px dist {:.4?} (true {:?}), {} views, RMS {:.3} px",
        l.fx,
        100.0 * (l.fx / lens.fx - 1.0),
        l.fy,
        100.0 * (l.fy / lens.fy - 1.0),
        l.cx - lens.cx,
        l.cy - lens.cy,
        l.dist,
        lens.k,
        cal.views.len(),
        cal.rms_px
    );
    eprintln!("{msg}");
    assert!((l.fx / lens.fx - 1.0).abs() < 0.005, "{msg}");
    assert!((l.fy / lens.fy - 1.0).abs() < 0.005, "{msg}");
    assert!((l.cx - lens.cx).abs() < 2.0, "{msg}");
    assert!((l.cy - lens.cy).abs() < 2.0, "{msg}");
    assert!(cal.rms_px < 0.2, "{msg}");
    // The distortion itself: where it moves a point at the frame's corner, against truth.
    let corner = [0.55, 0.42];
    let shift = |k: [f64; 5]| {
        let r2 = corner[0] * corner[0] + corner[1] * corner[1];
        (k[0] * r2 + k[1] * r2 * r2 + k[4] * r2 * r2 * r2) * r2.sqrt() * lens.fx
    };
    let (got, want) = (shift(l.dist), shift(lens.k));
    assert!(
        (got - want).abs() < 1.0,
        "{msg}: radial shift at the corner {got:.2} px, true {want:.2} px"
    );
}

#[test]
fn calibration_recovers_lenses_from_views_rendered_by_other_code() {
    check(
        "other renderer, barrel k1 -0.3, off-centre",
        Lens {
            fx: 530.0,
            fy: 528.0,
            cx: 331.0,
            cy: 233.0,
            k: [-0.3, 0.1, 0.0, 0.0, 0.0],
        },
        14,
    );
    check(
        "other renderer, mild webcam",
        Lens {
            fx: 610.0,
            fy: 610.0,
            cx: 318.0,
            cy: 242.0,
            k: [-0.06, 0.02, 0.0005, -0.0004, 0.0],
        },
        14,
    );
}
