//! Busy table tops for the textured benchmark frames: strong wood grain with knots and joints,
//! corrugated cardboard with print and tape, printed tablecloths, newspaper.
//!
//! Each is painted once per seed into a periodic albedo canvas of [`SIDE`] x [`SIDE`] texels
//! of [`TEXEL_MM`] (a 512 mm tile), finer than the plain surfaces' 1 mm, so that grain lines,
//! letters and weave reach the pixels. They are meant to be hard for a tag detector, as real
//! tables are: many dark blobs and holes of every size up to a tag's, dark lines and squares.
//! The renderer samples the canvas as it does the plain surfaces (one bilinear lookup).

use crate::rng::{mix, Rng};
use crate::scene::Surface;

/// Texels per side of a busy surface's canvas.
pub(crate) const SIDE: usize = 1024;
/// Texel size of a busy surface, mm.
pub(crate) const TEXEL_MM: f32 = 0.5;
/// The canvas's period, mm.
const PERIOD: f32 = SIDE as f32 * TEXEL_MM;

/// A periodic albedo canvas, row-major.
struct Canvas {
    px: Vec<f32>,
}

/// Uniform in [0, 1) from a hash.
fn unit(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// Periodic value noise in [0, 1): `cells` lattice cells across the tile, at point (x, y) mm.
fn noise(seed: u64, cells: usize, x: f32, y: f32) -> f32 {
    let k = cells as f32 / PERIOD;
    let (fx, fy) = (x * k, y * k);
    let (x0, y0) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - x0, fy - y0);
    let p = cells as i64;
    let h = |i: i64, j: i64| {
        let (i, j) = (i.rem_euclid(p) as u64, j.rem_euclid(p) as u64);
        unit(mix(seed ^ (i << 32) ^ j))
    };
    let (ix, iy) = (x0 as i64, y0 as i64);
    let sx = tx * tx * (3.0 - 2.0 * tx);
    let sy = ty * ty * (3.0 - 2.0 * ty);
    let a = h(ix, iy) + (h(ix + 1, iy) - h(ix, iy)) * sx;
    let b = h(ix, iy + 1) + (h(ix + 1, iy + 1) - h(ix, iy + 1)) * sx;
    a + (b - a) * sy
}

/// The shortest periodic offset from `a` to `b`, mm.
fn wrap_d(d: f32) -> f32 {
    d - PERIOD * (d / PERIOD).round()
}

fn smooth(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A rotated ellipse's approximate signed distance, mm (negative inside).
fn ellipse(x: f32, y: f32, rx: f32, ry: f32, c: f32, s: f32) -> f32 {
    let lx = c * x + s * y;
    let ly = -s * x + c * y;
    let q = ((lx / rx).powi(2) + (ly / ry).powi(2)).sqrt();
    (q - 1.0) * rx.min(ry)
}

/// A rotated box's signed distance, mm (half sides `hx`, `hy`).
fn boxd(x: f32, y: f32, hx: f32, hy: f32, c: f32, s: f32) -> f32 {
    let lx = (c * x + s * y).abs() - hx;
    let ly = (-s * x + c * y).abs() - hy;
    (lx.max(0.0).powi(2) + ly.max(0.0).powi(2)).sqrt() + lx.max(ly).min(0.0)
}

impl Canvas {
    fn new(fill: f32) -> Canvas {
        Canvas {
            px: vec![fill; SIDE * SIDE],
        }
    }

    /// Sets every texel to `f(x, y, old)` (x, y in mm).
    fn each(&mut self, mut f: impl FnMut(f32, f32, f32) -> f32) {
        for j in 0..SIDE {
            let y = j as f32 * TEXEL_MM;
            for i in 0..SIDE {
                let p = &mut self.px[j * SIDE + i];
                *p = f(i as f32 * TEXEL_MM, y, *p);
            }
        }
    }

    /// Paints albedo `a` (opacity `alpha`) over the shape around (cx, cy) mm whose signed
    /// distance `sdf(dx, dy)` is given relative to that centre, within `reach` mm of it;
    /// edges are anti-aliased over a texel. With `multiply`, scales the albedo by `a` instead.
    #[allow(clippy::too_many_arguments)]
    fn paint(
        &mut self,
        cx: f32,
        cy: f32,
        reach: f32,
        a: f32,
        alpha: f32,
        multiply: bool,
        sdf: impl Fn(f32, f32) -> f32,
    ) {
        let i0 = ((cx - reach) / TEXEL_MM).floor() as i64;
        let i1 = ((cx + reach) / TEXEL_MM).ceil() as i64;
        let j0 = ((cy - reach) / TEXEL_MM).floor() as i64;
        let j1 = ((cy + reach) / TEXEL_MM).ceil() as i64;
        let n = SIDE as i64;
        for j in j0..=j1 {
            let dy = j as f32 * TEXEL_MM - cy;
            let row = j.rem_euclid(n) as usize * SIDE;
            for i in i0..=i1 {
                let d = sdf(i as f32 * TEXEL_MM - cx, dy);
                let cov = (0.5 - d / TEXEL_MM).clamp(0.0, 1.0) * alpha;
                if cov > 0.0 {
                    let p = &mut self.px[row + i.rem_euclid(n) as usize];
                    let target = if multiply { *p * a } else { a };
                    *p += (target - *p) * cov;
                }
            }
        }
    }

    fn disk(&mut self, cx: f32, cy: f32, r: f32, a: f32) {
        self.paint(cx, cy, r + 1.0, a, 1.0, false, |x, y| {
            (x * x + y * y).sqrt() - r
        });
    }

    fn rect(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, a: f32, alpha: f32) {
        let (hx, hy) = (0.5 * (x1 - x0), 0.5 * (y1 - y0));
        self.paint(
            0.5 * (x0 + x1),
            0.5 * (y0 + y1),
            hx.max(hy) + 1.0,
            a,
            alpha,
            false,
            |x, y| boxd(x, y, hx, hy, 1.0, 0.0),
        );
    }
}

/// Paints a line of text from `x0` to `x1` mm, baseline at `y` mm, letters `h` mm tall in
/// ink `ink`; `bold` thickens the strokes. Letters are two or three strokes (stems, bars,
/// bowls), so many have holes, as print does; words are 2-9 letters.
#[allow(clippy::too_many_arguments)]
fn text_line(
    c: &mut Canvas,
    rng: &mut Rng,
    x0: f32,
    x1: f32,
    y: f32,
    h: f32,
    ink: f32,
    bold: bool,
) {
    let w = if bold { 0.22 * h } else { 0.13 * h };
    let mut x = x0;
    let mut left = 2 + rng.next_u64() % 8;
    while x < x1 - 0.6 * h {
        let gw = h * rng.range(0.45, 0.8) as f32;
        let (cx, cy) = (x + 0.5 * gw, y - 0.5 * h);
        let kind = rng.next_u64();
        let hw = 0.5 * w;
        // Stems left and right, bars top, middle and bottom, a bowl.
        if kind & 1 != 0 {
            c.rect(x, y - h, x + w, y, ink, 1.0);
        }
        if kind & 2 != 0 {
            c.rect(x + gw - w, y - h, x + gw, y, ink, 1.0);
        }
        if kind & 4 != 0 {
            c.rect(x, y - h, x + gw, y - h + w, ink, 1.0);
        }
        if kind & 8 != 0 {
            c.rect(x, cy - hw, x + gw, cy + hw, ink, 1.0);
        }
        if kind & 16 != 0 {
            c.rect(x, y - w, x + gw, y, ink, 1.0);
        }
        if kind & 0xe0 < 0x80 || kind & 0x1f == 0 {
            let (rx, ry) = (0.5 * gw, 0.5 * h);
            c.paint(cx, cy, rx.max(ry) + 1.0, ink, 1.0, false, |dx, dy| {
                ellipse(dx, dy, rx, ry, 1.0, 0.0).abs() - hw
            });
        }
        x += gw + 0.12 * h;
        left -= 1;
        if left == 0 {
            x += 0.45 * h;
            left = 2 + rng.next_u64() % 8;
        }
    }
}

/// Wood: planks 60-150 mm wide along x with dark late-wood rings 2.5-9 mm apart (45-75 %
/// darker), warped into arches, bent round dark knots 16-60 mm long; dark joints between planks and across them.
/// `dark` stains it walnut-dark (albedo about 0.04-0.12).
fn wood(c: &mut Canvas, seed: u64, dark: bool) {
    struct Knot {
        x: f32,
        y: f32,
        rx: f32,
        ry: f32,
        a: f32,
    }
    struct Plank {
        y0: f32,
        y1: f32,
        tone: f32,
        spacing: f32,
        depth: f32,
        slope: f32,
        phase: f32,
        knots: Vec<Knot>,
        ends: Vec<f32>,
    }
    let mut rng = Rng::new(seed ^ 0x300d);
    let mut planks = Vec::new();
    let mut y = 0.0f32;
    while y < PERIOD - 1.0 {
        let mut w = rng.range(60.0, 150.0) as f32;
        if PERIOD - (y + w) < 60.0 {
            w = PERIOD - y;
        }
        let (lo, hi) = if dark { (0.06, 0.13) } else { (0.22, 0.52) };
        let tone = rng.range(lo, hi) as f32;
        let n_knots = rng.next_u64() % 5;
        let knots = (0..n_knots)
            .map(|_| {
                let rx = rng.range(8.0, 30.0) as f32;
                Knot {
                    x: rng.range(0.0, PERIOD as f64) as f32,
                    y: y + rng.range(0.15, 0.85) as f32 * w,
                    rx,
                    ry: rx / rng.range(1.3, 2.4) as f32,
                    a: tone * rng.range(0.15, 0.45) as f32,
                }
            })
            .collect();
        let ends = (0..rng.next_u64() % 3)
            .map(|_| rng.range(0.0, PERIOD as f64) as f32)
            .collect();
        planks.push(Plank {
            y0: y,
            y1: y + w,
            tone,
            spacing: rng.range(2.5, 9.0) as f32,
            depth: rng.range(0.45, 0.75) as f32,
            slope: rng.range(-0.04, 0.04) as f32,
            phase: rng.range(0.0, 100.0) as f32,
            knots,
            ends,
        });
        y += w;
    }
    let s = mix(seed);
    let joint = if dark { 0.015 } else { 0.035 };
    let mut p = 0;
    c.each(|x, y, _| {
        while y >= planks[p].y1 && p + 1 < planks.len() {
            p += 1;
        }
        if y < planks[p].y0 {
            p = 0;
        }
        let pl = &planks[p];
        let v = y - pl.y0;
        if v < 1.5 || pl.y1 - y < 0.5 {
            return joint;
        }
        if pl.ends.iter().any(|&e| wrap_d(x - e).abs() < 0.8) {
            return joint;
        }
        let ps = s ^ (p as u64 * 0x9e37);
        let mut warp = 40.0 * (noise(ps, 4, x, y) - 0.5)
            + 10.0 * (noise(ps ^ 4, 12, x, y) - 0.5)
            + 3.0 * (noise(ps ^ 1, 32, x, y) - 0.5);
        let mut knot_a = None;
        for k in &pl.knots {
            let dx = wrap_d(x - k.x);
            let dy = y - k.y;
            let q = ((dx / k.rx).powi(2) + (dy / k.ry).powi(2)).sqrt();
            // Rings flow round the knot: pushed away from its axis, most near it.
            warp += dy.signum() * k.ry * 2.0 * (-0.5 * q * q).exp() * (1.0 - (-q * 3.0).exp());
            if q < 1.0 {
                knot_a = Some(k.a * (0.7 + 0.5 * q));
            } else if q < 1.2 {
                knot_a = Some(k.a * 0.6);
            }
        }
        if let Some(a) = knot_a {
            return a;
        }
        let phase = (v + warp + pl.slope * x) / pl.spacing + pl.phase;
        let f = phase - phase.floor();
        let late = smooth(0.45, 0.8, f) * (1.0 - smooth(0.92, 1.0, f));
        let pores = noise(ps ^ 2, 512, x * 0.125, y * 2.0) - 0.5;
        let streak = noise(ps ^ 3, 64, x * 0.25, y * 4.0) - 0.5;
        pl.tone * (1.0 - pl.depth * late) * (1.0 + 0.12 * pores + 0.15 * streak)
    });
}

/// Glyph-like print: `lines` lines of text at `h` mm in a block from (x, y).
#[allow(clippy::too_many_arguments)]
fn text_block(
    c: &mut Canvas,
    rng: &mut Rng,
    x: f32,
    y: f32,
    width: f32,
    h: f32,
    lines: usize,
    ink: f32,
    bold: bool,
) {
    for l in 0..lines {
        let end = if l + 1 == lines {
            x + width * rng.range(0.3, 1.0) as f32
        } else {
            x + width
        };
        text_line(c, rng, x, end, y + h + l as f32 * 1.5 * h, h, ink, bold);
    }
}

/// Corrugated cardboard: two or three box panels (kraft tones 0.3-0.5, flutes 7-8 mm apart
/// showing through, mottling and fibres) with dark gaps between them, printed words, symbols
/// and a barcode in dark ink, brown packing tape with darker edges and wrinkles, water stains.
fn cardboard(c: &mut Canvas, seed: u64) {
    let mut rng = Rng::new(seed ^ 0xca4d);
    let s = mix(seed);
    let n = 2 + (rng.next_u64() % 2) as usize;
    let cuts: Vec<f32> = (0..n)
        .map(|k| (k as f32 + rng.range(0.0, 0.6) as f32) * PERIOD / n as f32)
        .collect();
    let vertical = rng.next_u64() & 1 == 0;
    let panels: Vec<(f32, f32, bool)> = (0..n)
        .map(|_| {
            (
                rng.range(0.30, 0.50) as f32,
                rng.range(7.0, 8.5) as f32,
                rng.next_u64() & 1 == 0,
            )
        })
        .collect();
    c.each(|x, y, _| {
        let t = if vertical { x } else { y };
        let k = cuts.iter().rposition(|&q| t >= q).unwrap_or(n - 1);
        let gap = cuts.iter().any(|&q| wrap_d(t - q).abs() < 1.5);
        if gap {
            return 0.06;
        }
        let (tone, flute, along) = panels[k];
        let f = if along { x } else { y };
        let corr = (f * core::f32::consts::TAU / flute).sin();
        let blotch = noise(s ^ k as u64, 8, x, y) - 0.5;
        let mottle = noise(s ^ 7, 128, x, y) - 0.5;
        let fibre = noise(s ^ 9, 512, x * 0.25, y * 2.0) - 0.5;
        tone * (1.0 + 0.06 * corr + 0.22 * blotch + 0.12 * mottle + 0.14 * fibre)
    });
    let ink = || 0.05f32;
    // Printed words and lines.
    for _ in 0..3 + rng.next_u64() % 4 {
        let h = rng.range(5.0, 24.0) as f32;
        let (x, y) = (
            rng.range(0.0, PERIOD as f64) as f32,
            rng.range(0.0, PERIOD as f64) as f32,
        );
        let width = h * rng.range(4.0, 14.0) as f32;
        let lines = 1 + (rng.next_u64() % 4) as usize;
        let bold = rng.next_u64() & 1 == 0;
        text_block(c, &mut rng, x, y, width, h, lines, ink(), bold);
    }
    // Handling symbols about a tag's size: rings, arrows (a box and a triangle), glasses.
    for _ in 0..2 + rng.next_u64() % 4 {
        let (x, y) = (
            rng.range(0.0, PERIOD as f64) as f32,
            rng.range(0.0, PERIOD as f64) as f32,
        );
        let r = rng.range(10.0, 30.0) as f32;
        match rng.next_u64() % 3 {
            0 => c.paint(x, y, r + 1.0, ink(), 1.0, false, |dx, dy| {
                ((dx * dx + dy * dy).sqrt() - r).abs() - 0.12 * r
            }),
            1 => {
                c.rect(x - 0.2 * r, y - r, x + 0.2 * r, y + 0.2 * r, ink(), 1.0);
                // An arrow: a stem and a square head turned 45 degrees.
                let h = core::f32::consts::FRAC_1_SQRT_2;
                c.paint(x, y - 0.3 * r, r, ink(), 1.0, false, |dx, dy| {
                    boxd(dx, dy, 0.45 * r, 0.45 * r, h, h).max(dy)
                });
            }
            _ => {
                c.rect(x - r, y - r, x + r, y + r, ink(), 1.0);
                c.rect(x - 0.8 * r, y - 0.8 * r, x + 0.8 * r, y + 0.8 * r, 0.4, 1.0);
                c.disk(x, y, 0.4 * r, ink());
            }
        }
    }
    // A barcode.
    {
        let (mut x, y) = (
            rng.range(0.0, PERIOD as f64) as f32,
            rng.range(0.0, PERIOD as f64) as f32,
        );
        let hgt = rng.range(15.0, 30.0) as f32;
        c.rect(x - 4.0, y - 4.0, x + 50.0, y + hgt + 4.0, 0.75, 1.0);
        for _ in 0..30 {
            let w = rng.range(0.4, 1.6) as f32;
            c.rect(x, y, x + w, y + hgt, ink(), 1.0);
            x += w + rng.range(0.4, 1.6) as f32;
        }
    }
    // Packing tape: 48 mm wide, a little lighter, darker edges and wrinkles across.
    for _ in 0..1 + rng.next_u64() % 3 {
        let along_x = rng.next_u64() & 1 == 0;
        let at = rng.range(0.0, PERIOD as f64) as f32;
        let k = rng.range(1.1, 1.35) as f32;
        c.each(|x, y, a| {
            let d = wrap_d((if along_x { y } else { x }) - at).abs();
            if d > 24.0 {
                a
            } else if d > 23.0 {
                a * 0.7
            } else {
                a * k
            }
        });
        for _ in 0..8 {
            let u = rng.range(0.0, PERIOD as f64) as f32;
            let off = rng.range(-20.0, 20.0) as f32;
            let len = rng.range(3.0, 12.0) as f32;
            let (cx, cy) = if along_x {
                (u, at + off)
            } else {
                (at + off, u)
            };
            let (ang_c, ang_s) = if along_x {
                (0.2f32, 0.98f32)
            } else {
                (0.98, 0.2)
            };
            c.paint(cx, cy, len + 1.0, 0.75, 1.0, true, |dx, dy| {
                boxd(dx, dy, 0.5, len, ang_c, ang_s)
            });
        }
    }
    // Water stains: a darker ring round a slightly darker patch.
    for _ in 0..rng.next_u64() % 4 {
        let (x, y) = (
            rng.range(0.0, PERIOD as f64) as f32,
            rng.range(0.0, PERIOD as f64) as f32,
        );
        let r = rng.range(15.0, 45.0) as f32;
        c.paint(x, y, r + 2.0, 0.9, 1.0, true, |dx, dy| {
            (dx * dx + dy * dy).sqrt() - r
        });
        c.paint(x, y, r + 2.0, 0.7, 1.0, true, |dx, dy| {
            ((dx * dx + dy * dy).sqrt() - r).abs() - 1.2
        });
    }
}

/// A printed tablecloth: gingham checks, plaid, florals or polka dots, with the weave and
/// ironing creases showing. Light ground (0.55-0.85) with dark print, or with `dark` a dark
/// ground (0.03-0.07) with mid-grey print.
fn tablecloth(c: &mut Canvas, seed: u64, dark: bool) {
    let mut rng = Rng::new(seed ^ 0xc107);
    let s = mix(seed);
    let (ground, print) = if dark {
        (rng.range(0.03, 0.07) as f32, rng.range(0.18, 0.35) as f32)
    } else {
        (rng.range(0.55, 0.85) as f32, rng.range(0.04, 0.12) as f32)
    };
    let kind = rng.next_u64() % 4;
    match kind {
        // Gingham: squares of one period that divides the tile, 12-40 mm.
        0 | 1 => {
            let n = if kind == 0 {
                rng.range(13.0, 43.0) as usize
            } else {
                rng.range(6.0, 16.0) as usize
            };
            let p = PERIOD / n as f32;
            // Plaid (kind 1) adds thin stripes inside each check.
            let thin = kind == 1;
            let mid = ground + (print - ground) * rng.range(0.45, 0.6) as f32;
            c.each(|x, y, _| {
                let band = |t: f32| {
                    let f = (t / p) - (t / p).floor();
                    let e = 0.6 / p;
                    let mut b = smooth(0.5 - e, 0.5 + e, f) * (1.0 - smooth(1.0 - e, 1.0, f));
                    if thin {
                        b = b.max(1.0 - smooth(0.0, e, (f - 0.25).abs() - 0.04));
                    }
                    b
                };
                let (bx, by) = (band(x), band(y));
                let one = ground + (mid - ground) * bx.max(by);
                one + (print - one) * bx * by
            });
        }
        // Florals: flowers of 20-70 mm on a jittered grid, dark centres, petals, leaves,
        // sprigs of small dots between.
        2 => {
            let n = rng.range(6.0, 13.0) as usize;
            let g = PERIOD / n as f32;
            c.each(|_, _, _| ground);
            for gj in 0..n {
                for gi in 0..n {
                    let cx = (gi as f32 + 0.5) * g + rng.range(-0.3, 0.3) as f32 * g;
                    let cy = (gj as f32 + 0.5) * g + rng.range(-0.3, 0.3) as f32 * g;
                    let r = g * rng.range(0.2, 0.42) as f32;
                    let petals = 5 + rng.next_u64() % 4;
                    let turn = rng.range(0.0, 6.3) as f32;
                    let tone = ground + (print - ground) * rng.range(0.55, 1.0) as f32;
                    for k in 0..petals {
                        let a = turn + k as f32 * core::f32::consts::TAU / petals as f32;
                        let (sa, ca) = a.sin_cos();
                        let (px, py) = (cx + 0.55 * r * ca, cy + 0.55 * r * sa);
                        c.paint(px, py, 0.5 * r + 1.0, tone, 1.0, false, |dx, dy| {
                            ellipse(dx, dy, 0.45 * r, 0.22 * r, ca, sa)
                        });
                    }
                    c.disk(cx, cy, 0.22 * r, print);
                    for _ in 0..1 + rng.next_u64() % 3 {
                        let a = rng.range(0.0, 6.3) as f32;
                        let (sa, ca) = a.sin_cos();
                        let (lx, ly) = (cx + 1.3 * r * ca, cy + 1.3 * r * sa);
                        c.paint(lx, ly, 0.6 * r + 1.0, print, 1.0, false, |dx, dy| {
                            ellipse(dx, dy, 0.5 * r, 0.18 * r, ca, sa)
                        });
                    }
                    for _ in 0..3 + rng.next_u64() % 6 {
                        let (dx, dy) = (
                            rng.range(-0.5, 0.5) as f32 * g,
                            rng.range(-0.5, 0.5) as f32 * g,
                        );
                        c.disk(cx + dx, cy + dy, rng.range(1.2, 4.0) as f32, print);
                    }
                }
            }
        }
        // Polka dots 8-28 mm across on a jittered lattice.
        _ => {
            let n = rng.range(10.0, 24.0) as usize;
            let g = PERIOD / n as f32;
            let r = g * rng.range(0.2, 0.38) as f32;
            c.each(|_, _, _| ground);
            for gj in 0..n {
                for gi in 0..n {
                    let shift = if gj & 1 == 0 { 0.0 } else { 0.5 };
                    let cx = (gi as f32 + 0.5 + shift) * g + rng.range(-0.05, 0.05) as f32 * g;
                    let cy = (gj as f32 + 0.5) * g;
                    c.disk(cx, cy, r, print);
                }
            }
        }
    }
    // Weave, slubs and creases: three ironing folds across the tile.
    let folds: Vec<(f32, bool)> = (0..3)
        .map(|_| {
            (
                rng.range(0.0, PERIOD as f64) as f32,
                rng.next_u64() & 1 == 0,
            )
        })
        .collect();
    c.each(|x, y, a| {
        let weave =
            (x * core::f32::consts::TAU / 0.9).sin() * (y * core::f32::consts::TAU / 0.9).sin();
        let slub = noise(s ^ 4, 256, x, y) - 0.5;
        let mut k = 1.0 + 0.05 * weave + 0.08 * slub;
        for &(at, along_x) in &folds {
            let d = wrap_d((if along_x { y } else { x }) - at);
            k *= 1.0 - 0.18 * (-d * d / 8.0).exp() + 0.08 * (-(d - 4.0).powi(2) / 8.0).exp();
        }
        a * k
    });
}

/// Newspaper: newsprint (0.5-0.68) in columns 40-58 mm wide with rules between them; body
/// text (letters about 1.8 mm, lines 3.4 mm apart) in paragraphs, headlines of 5-14 mm bold
/// letters, half-tone photographs and boxed advertisements with reversed text.
fn newspaper(c: &mut Canvas, seed: u64) {
    let mut rng = Rng::new(seed ^ 0x9e75);
    let s = mix(seed);
    let paper = rng.range(0.5, 0.68) as f32;
    let ink = 0.05f32;
    c.each(|x, y, _| {
        paper * (1.0 + 0.06 * (noise(s, 16, x, y) - 0.5) + 0.04 * (noise(s ^ 1, 256, x, y) - 0.5))
    });
    let cols = rng.range(9.0, 13.0) as usize;
    let pitch = PERIOD / cols as f32;
    let gutter = 4.0;
    let width = pitch - gutter;
    for k in 0..cols {
        let x0 = k as f32 * pitch;
        // The column rule.
        c.rect(
            x0 + width + 0.5 * gutter - 0.15,
            0.0,
            x0 + width + 0.5 * gutter + 0.15,
            PERIOD,
            ink,
            0.8,
        );
        let mut y = rng.range(0.0, 30.0) as f32;
        while y < PERIOD {
            let u = rng.f64();
            if u < 0.2 {
                // A headline.
                let h = rng.range(5.0, 14.0) as f32;
                let lines = 1 + (rng.next_u64() % 3) as usize;
                text_block(c, &mut rng, x0, y, width, h, lines, ink, true);
                y += lines as f32 * 1.5 * h + 3.0;
            } else if u < 0.32 {
                // A photograph: dark and light areas in a 1 mm half-tone screen.
                let hgt = rng.range(30.0, 90.0) as f32;
                let ps = rng.next_u64();
                let (px0, py0) = (x0, y);
                for j in 0..(hgt / TEXEL_MM) as usize {
                    for i in 0..(width / TEXEL_MM) as usize {
                        let (xx, yy) = (px0 + i as f32 * TEXEL_MM, py0 + j as f32 * TEXEL_MM);
                        let tone = 0.7 * noise(ps, 24, xx, yy) + 0.3 * noise(ps ^ 5, 96, xx, yy);
                        let tone = smooth(0.25, 0.75, tone);
                        let screen = ((i + j) % 2) as f32 * 0.1 - 0.05;
                        let a = ink + (paper - ink) * (tone + screen).clamp(0.0, 1.0);
                        let jj = (yy / TEXEL_MM) as usize % SIDE;
                        let ii = (xx / TEXEL_MM) as usize % SIDE;
                        c.px[jj * SIDE + ii] = a;
                    }
                }
                y += hgt + 2.0;
                text_block(c, &mut rng, x0, y, width, 1.4, 2, ink, false);
                y += 6.0;
            } else if u < 0.38 {
                // An advertisement: a box with a big reversed word and some text.
                let hgt = rng.range(25.0, 60.0) as f32;
                c.rect(x0, y, x0 + width, y + 0.8, ink, 1.0);
                c.rect(x0, y + hgt - 0.8, x0 + width, y + hgt, ink, 1.0);
                c.rect(x0, y, x0 + 0.8, y + hgt, ink, 1.0);
                c.rect(x0 + width - 0.8, y, x0 + width, y + hgt, ink, 1.0);
                let bh = rng.range(8.0, 16.0) as f32;
                c.rect(x0 + 3.0, y + 3.0, x0 + width - 3.0, y + 5.0 + bh, ink, 1.0);
                text_line(
                    c,
                    &mut rng,
                    x0 + 5.0,
                    x0 + width - 5.0,
                    y + 4.0 + bh * 0.9,
                    bh * 0.75,
                    paper,
                    true,
                );
                text_block(
                    c,
                    &mut rng,
                    x0 + 3.0,
                    y + 8.0 + bh,
                    width - 6.0,
                    2.5,
                    3,
                    ink,
                    false,
                );
                y += hgt + 3.0;
            } else {
                // A paragraph.
                let lines = 3 + (rng.next_u64() % 14) as usize;
                let h = rng.range(1.6, 2.0) as f32;
                for l in 0..lines {
                    let indent = if l == 0 { 3.0 } else { 0.0 };
                    let end = if l + 1 == lines {
                        x0 + width * rng.range(0.2, 1.0) as f32
                    } else {
                        x0 + width
                    };
                    text_line(
                        c,
                        &mut rng,
                        x0 + indent,
                        end,
                        y + h + l as f32 * 1.75 * h,
                        h,
                        ink,
                        false,
                    );
                }
                y += lines as f32 * 1.75 * h + 1.5;
            }
        }
    }
    // A fold across the page.
    let at = rng.range(0.0, PERIOD as f64) as f32;
    c.each(|x, _, a| {
        let d = wrap_d(x - at);
        a * (1.0 - 0.2 * (-d * d / 6.0).exp())
    });
}

/// The canvas of a busy surface, row-major, [`SIDE`] x [`SIDE`]; `None` for the plain ones.
pub(crate) fn paint(surface: Surface, seed: u64) -> Option<Vec<f32>> {
    let mut c = Canvas::new(0.0);
    match surface {
        Surface::Oak => wood(&mut c, seed, false),
        Surface::Walnut => wood(&mut c, seed, true),
        Surface::Corrugated => cardboard(&mut c, seed),
        Surface::Tablecloth => tablecloth(&mut c, seed, false),
        Surface::DarkTablecloth => tablecloth(&mut c, seed, true),
        Surface::Newspaper => newspaper(&mut c, seed),
        Surface::Cardboard | Surface::Wood | Surface::Paper | Surface::Dark => return None,
    }
    Some(c.px)
}
