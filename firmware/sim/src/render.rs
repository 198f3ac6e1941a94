//! The renderer: a [`Scene`] and a noise seed in, an 8-bit Y plane and its ground truth out.
//!
//! Stages per frame: table (ray/table intersection, texture, light), tags far to near (exact
//! ray/plane intersection, box-filter coverage from [`TagGrid`], motion blur by averaging
//! sub-exposure poses), hands and occluders (lowest first), defocus blur, exposure with vignetting, shot and read noise,
//! gamma tone curve and quantisation. All buffers are allocated by [`Renderer::new`]; the
//! undistorted ray table is rebuilt only when the camera changes, the table texture only when
//! the surface or its seed changes.

use crate::camera::{mat_mul, mat_vec, Camera, Mat3};
use crate::occluder::{seg_seg, Capsule, Occluder};
use crate::response::{jpeg_roundtrip, Response};
use crate::rng::{mix, Rng};
use crate::scene::{Gloss, Hand, Lighting, Scene, TagPlacement, HAND_BOUNDS, PAPER_ALBEDO};
use crate::tag::{TagGrid, PAPER_HALF_FRACTION};
use crate::texture::Texture;
use crate::SimError;

/// Entries of the tone look-up table over sensor values 0..=1.
const LUT_STEPS: usize = 16384;
/// The display gamma of the tone curve.
const GAMMA: f64 = 2.2;

/// The tone curve: sensor value (0..1, 1 = saturation) to an 8-bit level.
pub fn tone(s: f64) -> u8 {
    (255.0 * s.clamp(0.0, 1.0).powf(1.0 / GAMMA)).round() as u8
}

/// The inverse of the tone curve for a (possibly averaged) level: the linear sensor value.
pub fn tone_inverse(level: f64) -> f64 {
    (level / 255.0).clamp(0.0, 1.0).powf(GAMMA)
}

/// A tag's planar pose on the table: centre (mm) and angle from table +x (degrees, ccw).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Planar {
    /// Centre x, mm.
    pub x_mm: f64,
    /// Centre y, mm.
    pub y_mm: f64,
    /// Angle from table +x to tag +x, degrees, counter-clockwise from above.
    pub theta_deg: f64,
}

/// Ground truth of one tag in one frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct TagTruth {
    /// Dictionary ID.
    pub id: u16,
    /// Outer-square corners TL, TR, BR, BL (docs/tag-spec.md order), distorted pixel coordinates;
    /// NaN (null in JSON) for a corner behind the camera or outside the lens model.
    pub corners: [[f64; 2]; 4],
    /// Rotation from the tag frame to the camera frame.
    #[serde(rename = "R")]
    pub r: [[f64; 3]; 3],
    /// Tag centre in the camera frame, mm.
    pub t: [f64; 3],
    /// Pose on the table.
    pub planar: Planar,
    /// Fraction of the outer square inside the image and not covered by a hand, an occluder
    /// or a nearer tag (0..=1, on a 12 x 12 grid of sample points; see [`crate::cover`] for
    /// which corners, cells and sides are hidden).
    pub visible: f64,
    /// Grey levels between paper and ink at the tag centre in a noise-free render; below
    /// about 10 the tag is washed out (saturated or too dark).
    pub contrast: f64,
    /// Side of the outer square, mm.
    pub size_mm: f64,
}

/// Ground truth of one frame.
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct FrameTruth {
    /// One entry per tag in the scene, in scene order.
    pub tags: Vec<TagTruth>,
}

/// Per-pixel light evaluation with the trigonometry done once per frame.
struct LightEval {
    ambient: f32,
    shadow: Option<[f32; 6]>,
    gradient: Option<[f32; 7]>,
    spot: Option<[f32; 4]>,
}

impl LightEval {
    fn new(l: &Lighting) -> LightEval {
        LightEval {
            ambient: l.ambient as f32,
            shadow: l.shadow.map(|s| {
                let (sn, cs) = s.normal_deg.to_radians().sin_cos();
                [
                    s.point_mm[0] as f32,
                    s.point_mm[1] as f32,
                    cs as f32,
                    sn as f32,
                    s.dark as f32,
                    s.penumbra_mm.max(1e-3) as f32,
                ]
            }),
            gradient: l.gradient.map(|g| {
                let (sn, cs) = g.direction_deg.to_radians().sin_cos();
                [
                    g.center_mm[0] as f32,
                    g.center_mm[1] as f32,
                    cs as f32,
                    sn as f32,
                    (0.5 * g.length_mm.max(1.0)) as f32,
                    g.from as f32,
                    g.to as f32,
                ]
            }),
            spot: l.spot.map(|s| {
                [
                    s.center_mm[0] as f32,
                    s.center_mm[1] as f32,
                    (-1.0 / (2.0 * s.sigma_mm.max(1.0).powi(2))) as f32,
                    s.peak as f32,
                ]
            }),
        }
    }

    #[inline]
    fn at(&self, x: f32, y: f32) -> f32 {
        let mut e = self.ambient;
        if let Some([px, py, c, s, dark, w]) = self.shadow {
            let d = (x - px) * c + (y - py) * s;
            e *= dark + (1.0 - dark) * smooth(-w, w, d);
        }
        if let Some([px, py, c, s, h, from, to]) = self.gradient {
            let d = (x - px) * c + (y - py) * s;
            e *= from + (to - from) * smooth(-h, h, d);
        }
        if let Some([px, py, k, peak]) = self.spot {
            let dx = x - px;
            let dy = y - py;
            e += peak * fast_exp((dx * dx + dy * dy) * k);
        }
        e
    }
}

/// exp(x) for x <= 0 to about 2e-5 relative (f32::exp is a libm call per pixel);
/// below -80 it returns 0.
#[inline]
fn fast_exp(x: f32) -> f32 {
    if x < -80.0 {
        return 0.0;
    }
    let y = x * core::f32::consts::LOG2_E;
    let i = y as i32 - (y < 0.0 && y != (y as i32) as f32) as i32;
    let f = y - i as f32;
    // 2^f on [0, 1) as the degree-6 Taylor series of exp(f ln 2).
    let l = core::f32::consts::LN_2 * f;
    let p = 1.0
        + l * (1.0
            + l * (0.5
                + l * (1.0 / 6.0 + l * (1.0 / 24.0 + l * (1.0 / 120.0 + l * (1.0 / 720.0))))));
    p * f32::from_bits(((i + 127) as u32) << 23)
}

#[inline]
fn smooth(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A pixel rectangle `[x0, x1) x [y0, y1)`.
#[derive(Debug, Clone, Copy)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    fn w(&self) -> usize {
        self.x1 - self.x0
    }
}

/// Something drawn over the tags.
enum Over<'a> {
    Hand(&'a Hand),
    Occluder(&'a Occluder),
}

/// The frame renderer; reuse one for many frames of the same size.
pub struct Renderer {
    width: usize,
    height: usize,
    /// Per pixel: undistorted ray (x, y) with z = 1; x is NaN where the lens has no ray.
    rays: Vec<[f32; 2]>,
    /// Per pixel: 1 / (1 + r^2)^2, the cos^4 fall-off, for vignetting.
    falloff: Vec<f32>,
    ray_camera: Option<Camera>,
    lin: Vec<f32>,
    tmp: Vec<f32>,
    uv: Vec<[f32; 2]>,
    acc: Vec<[f32; 2]>,
    texture: Option<Texture>,
    lut: Vec<u8>,
    lut_response: Response,
    out: Vec<u8>,
}

/// One object's pose during (part of) the exposure, relative to the camera centre.
struct PlanePose {
    /// Plane origin minus camera centre, table frame.
    oc: [f32; 3],
    eu: [f32; 3],
    ev: [f32; 3],
    n: [f32; 3],
}

impl Renderer {
    /// A renderer for `width` x `height` frames; allocates every buffer now.
    pub fn new(width: usize, height: usize) -> Result<Renderer, SimError> {
        let ok = crate::MIN_SIDE..=crate::MAX_SIDE;
        if !ok.contains(&width) || !ok.contains(&height) {
            return Err(SimError::BadSize { width, height });
        }
        let n = width * height;
        let lut = (0..=LUT_STEPS)
            .map(|i| tone(i as f64 / LUT_STEPS as f64))
            .collect();
        Ok(Renderer {
            width,
            height,
            rays: vec![[0.0; 2]; n],
            falloff: vec![1.0; n],
            ray_camera: None,
            lin: vec![0.0; n],
            tmp: vec![0.0; n],
            uv: vec![[0.0; 2]; n],
            acc: vec![[0.0; 2]; n],
            texture: None,
            lut,
            lut_response: Response::default(),
            out: vec![0; n],
        })
    }

    /// Frame width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Frame height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The last rendered frame: GREY, tightly packed (`stride = width`), row 0 at the top.
    pub fn pixels(&self) -> &[u8] {
        &self.out
    }

    /// Renders `scene` with sensor noise drawn from `seed`; returns the ground truth.
    /// The same scene and seed give the same bytes.
    pub fn render(&mut self, scene: &Scene, seed: u64) -> Result<FrameTruth, SimError> {
        scene.validate()?;
        let cam = &scene.camera;
        if (cam.width, cam.height) != (self.width, self.height) {
            return Err(SimError::SizeMismatch {
                renderer: (self.width, self.height),
                camera: (cam.width, cam.height),
            });
        }
        if self.ray_camera.as_ref() != Some(cam) {
            self.build_rays(cam);
        }
        let key = (scene.surface, scene.texture_seed);
        if self.texture.as_ref().is_none_or(|t| t.key != key) {
            self.texture = Some(Texture::new(scene.surface, scene.texture_seed));
        }
        let light = LightEval::new(&scene.lighting);
        let rwc = to_f32(&scene.placement.world_from_camera());
        let c = scene.placement.center();
        self.draw_table(&rwc, c, &light, cam.fx as f32);

        let mut order: Vec<usize> = (0..scene.tags.len()).collect();
        let dist = |t: &TagPlacement| {
            let o = t.center_at(0.0);
            (o[0] - c[0]).powi(2) + (o[1] - c[1]).powi(2) + (o[2] - c[2]).powi(2)
        };
        order.sort_by(|&a, &b| dist(&scene.tags[b]).total_cmp(&dist(&scene.tags[a])));
        for &i in &order {
            self.draw_tag(scene, &scene.tags[i], &rwc, c, &light)?;
        }
        // Hands and occluders together, lowest first (a stable sort: hands alone keep the
        // order they always had).
        let mut over: Vec<(f64, Over<'_>)> = scene
            .hands
            .iter()
            .map(|h| (h.height_mm, Over::Hand(h)))
            .chain(
                scene
                    .occluders
                    .iter()
                    .map(|o| (o.base_height_mm(), Over::Occluder(o))),
            )
            .collect();
        over.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (_, o) in over {
            match o {
                Over::Hand(h) => self.draw_hand(h, &rwc, c, &light),
                Over::Occluder(o) => self.draw_occluder(scene, o, &light),
            }
        }
        if scene.defocus_px > 0.05 {
            self.blur(scene.defocus_px as f32);
        }
        if self.lut_response != scene.response {
            let r = scene.response;
            for (i, v) in self.lut.iter_mut().enumerate() {
                *v = r
                    .level(i as f64 / LUT_STEPS as f64)
                    .round()
                    .clamp(0.0, 255.0) as u8;
            }
            self.lut_response = r;
        }
        self.expose(&scene.lighting, scene.noise, seed);
        if scene.response.jpeg_quality > 0 {
            jpeg_roundtrip(
                &mut self.out,
                self.width,
                self.height,
                scene.response.jpeg_quality,
            );
        }
        Ok(truth(scene))
    }

    #[inline(never)]
    fn build_rays(&mut self, cam: &Camera) {
        for y in 0..self.height {
            for x in 0..self.width {
                let (r, q) = match cam.undistort(x as f64, y as f64) {
                    Some([u, v]) => ([u as f32, v as f32], 1.0 / (1.0 + u * u + v * v).powi(2)),
                    None => ([f32::NAN, f32::NAN], 1.0),
                };
                self.rays[y * self.width + x] = r;
                self.falloff[y * self.width + x] = q as f32;
            }
        }
        self.ray_camera = Some(*cam);
    }

    #[inline(never)]
    fn draw_table(&mut self, r: &[[f32; 3]; 3], c: [f64; 3], light: &LightEval, fx: f32) {
        let Some(tex) = self.texture.as_ref() else {
            return;
        };
        let (cx, cy, cz) = (c[0] as f32, c[1] as f32, c[2] as f32);
        if tex.filtered() {
            // A busy surface: average the texture over the pixel's footprint on the table
            // (a pixel's side at the point's depth, stretched by the incidence: the geometric
            // mean of the two axes).
            let k = 1.0 / fx.max(1.0);
            for (out, ray) in self.lin.iter_mut().zip(&self.rays) {
                let d = rot(r, ray);
                if d[2].is_nan() || d[2] >= -1e-6 {
                    *out = 0.0;
                    continue;
                }
                let t = -cz / d[2];
                let x = cx + t * d[0];
                let y = cy + t * d[1];
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let slant = (len / -d[2]).sqrt();
                let foot = t * k * slant;
                *out = tex.sample_filtered(x, y, foot) * light.at(x, y);
            }
            return;
        }
        for (out, ray) in self.lin.iter_mut().zip(&self.rays) {
            let d = rot(r, ray);
            // Also catches NaN rays (outside the lens model).
            if d[2].is_nan() || d[2] >= -1e-6 {
                *out = 0.0;
                continue;
            }
            let t = -cz / d[2];
            let x = cx + t * d[0];
            let y = cy + t * d[1];
            *out = tex.sample(x, y) * light.at(x, y);
        }
    }

    /// The pixel box that holds the paper square of `t` over the whole exposure.
    fn tag_bounds(&self, scene: &Scene, t: &TagPlacement, dts: &[f64]) -> Option<Rect> {
        let h = PAPER_HALF_FRACTION * t.size_mm;
        let rwt = t.world_from_tag();
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        for &dt in [dts[0], dts[dts.len() - 1]].iter() {
            let o = t.center_at(dt);
            for k in 0..16 {
                let s = -h + 2.0 * h * (k % 4) as f64 / 4.0;
                let p = match k / 4 {
                    0 => [s, -h],
                    1 => [h, s],
                    2 => [-s, h],
                    _ => [-h, -s],
                };
                let w = mat_vec(&rwt, [p[0], p[1], 0.0]);
                let w = [w[0] + o[0], w[1] + o[1], w[2] + o[2]];
                match scene.camera.project(scene.placement.to_camera(w)) {
                    Some([u, v]) => {
                        x0 = x0.min(u);
                        y0 = y0.min(v);
                        x1 = x1.max(u);
                        y1 = y1.max(v);
                    }
                    // Part of the tag is outside the lens model: scan the whole frame.
                    None => return Some(self.full()),
                }
            }
        }
        // Distortion bows the sides between the sampled points by well under a pixel.
        let m = 3.0;
        self.clip(x0 - m, y0 - m, x1 + m, y1 + m)
    }

    fn full(&self) -> Rect {
        Rect {
            x0: 0,
            y0: 0,
            x1: self.width,
            y1: self.height,
        }
    }

    fn clip(&self, x0: f64, y0: f64, x1: f64, y1: f64) -> Option<Rect> {
        let r = Rect {
            x0: x0.floor().clamp(0.0, self.width as f64) as usize,
            y0: y0.floor().clamp(0.0, self.height as f64) as usize,
            x1: (x1.ceil() + 1.0).clamp(0.0, self.width as f64) as usize,
            y1: (y1.ceil() + 1.0).clamp(0.0, self.height as f64) as usize,
        };
        (r.x1 > r.x0 && r.y1 > r.y0).then_some(r)
    }

    /// Fills `uv` over `rect` with plane coordinates of each pixel's ray (NaN: no hit).
    fn plane_coords(&mut self, rect: Rect, r: &[[f32; 3]; 3], p: &PlanePose) {
        let w = rect.w();
        let nd_o = dot(p.n, p.oc);
        let eu_o = dot(p.eu, p.oc);
        let ev_o = dot(p.ev, p.oc);
        for y in rect.y0..rect.y1 {
            let row = &self.rays[y * self.width + rect.x0..y * self.width + rect.x1];
            let out = &mut self.uv[(y - rect.y0) * w..(y - rect.y0 + 1) * w];
            for (o, ray) in out.iter_mut().zip(row) {
                let d = rot(r, ray);
                let den = dot(p.n, d);
                let t = nd_o / den;
                *o = if den.abs() > 1e-7 && t > 0.0 {
                    [t * dot(p.eu, d) - eu_o, t * dot(p.ev, d) - ev_o]
                } else {
                    [f32::NAN, f32::NAN]
                };
            }
        }
    }

    #[inline(never)]
    fn draw_tag(
        &mut self,
        scene: &Scene,
        t: &TagPlacement,
        r: &[[f32; 3]; 3],
        c: [f64; 3],
        light: &LightEval,
    ) -> Result<(), SimError> {
        let grid = TagGrid::new(t.id, t.size_mm)?;
        let exposure_s = scene.exposure_ms * 1e-3;
        let o = t.center_at(0.0);
        let range = ((o[0] - c[0]).powi(2) + (o[1] - c[1]).powi(2) + (o[2] - c[2]).powi(2)).sqrt();
        let speed = (t.velocity_mm_s[0].powi(2) + t.velocity_mm_s[1].powi(2)).sqrt();
        let blur_px = speed * exposure_s * scene.camera.fx / range.max(1.0);
        // Half-pixel steps make the averaged sub-poses indistinguishable from a smooth smear.
        let steps = if blur_px > 0.25 {
            ((blur_px / 0.5).ceil() as usize + 1).min(64)
        } else {
            1
        };
        let dts: Vec<f64> = if steps == 1 {
            vec![0.0]
        } else {
            (0..steps)
                .map(|k| (k as f64 / (steps - 1) as f64 - 0.5) * exposure_s)
                .collect()
        };
        let Some(rect) = self.tag_bounds(scene, t, &dts) else {
            return Ok(());
        };
        let w = rect.w();
        let hgt = rect.y1 - rect.y0;
        self.acc[..w * hgt].fill([0.0, 0.0]);
        let rwt = t.world_from_tag();
        let col = |k: usize| [rwt[0][k] as f32, rwt[1][k] as f32, rwt[2][k] as f32];
        let (eu, ev, n) = (col(0), col(1), col(2));
        // Light falls mostly from above: a tilted tag catches less of it.
        let shade = 0.3 + 0.7 * n[2].abs();
        let ink = t.ink.albedo() * shade;
        let paper = PAPER_ALBEDO * shade;
        let weight = 1.0 / steps as f32;
        let half = grid.half_paper();
        let gloss: Option<Gloss> = scene.gloss;
        for &dt in &dts {
            let o = t.center_at(dt);
            let pose = PlanePose {
                oc: [
                    (o[0] - c[0]) as f32,
                    (o[1] - c[1]) as f32,
                    (o[2] - c[2]) as f32,
                ],
                eu,
                ev,
                n,
            };
            self.plane_coords(rect, r, &pose);
            let (ox, oy) = (o[0] as f32, o[1] as f32);
            for j in 0..hgt {
                for i in 0..w {
                    let k = j * w + i;
                    let [u, v] = self.uv[k];
                    if !(u.abs() < half + 40.0 && v.abs() < half + 40.0) {
                        continue;
                    }
                    let (du, dv) = self.derivatives(k, i, j, w, hgt);
                    let hu = 0.5 * (du[0].abs() + du[1].abs());
                    let hv = 0.5 * (dv[0].abs() + dv[1].abs());
                    let (ci, cp) = grid.coverage(u, v, hu, hv);
                    let a = ci + cp;
                    if a <= 0.0 {
                        continue;
                    }
                    let x = ox + u * eu[0] + v * ev[0];
                    let y = oy + u * eu[1] + v * ev[1];
                    let e = light.at(x, y);
                    let shine = gloss.map_or(0.0, |g| {
                        (g.at(x as f64, y as f64) * PAPER_ALBEDO as f64) as f32
                    });
                    let acc = &mut self.acc[k];
                    acc[0] += a * weight;
                    acc[1] += ((ci * ink + cp * paper) * e + a * shine) * weight;
                }
            }
        }
        self.composite(rect);
        Ok(())
    }

    /// Central (or one-sided) differences of `uv` at local pixel (i, j): (du/dx, du/dy),
    /// (dv/dx, dv/dy).
    #[inline]
    fn derivatives(
        &self,
        k: usize,
        i: usize,
        j: usize,
        w: usize,
        h: usize,
    ) -> ([f32; 2], [f32; 2]) {
        let here = self.uv[k];
        let pick = |a: Option<[f32; 2]>, b: Option<[f32; 2]>| -> [f32; 2] {
            let ok = |p: &[f32; 2]| p[0].is_finite();
            match (a.filter(ok), b.filter(ok)) {
                (Some(a), Some(b)) => [(b[0] - a[0]) * 0.5, (b[1] - a[1]) * 0.5],
                (Some(a), None) => [here[0] - a[0], here[1] - a[1]],
                (None, Some(b)) => [b[0] - here[0], b[1] - here[1]],
                (None, None) => [0.0, 0.0],
            }
        };
        let dx = pick(
            (i > 0).then(|| self.uv[k - 1]),
            (i + 1 < w).then(|| self.uv[k + 1]),
        );
        let dy = pick(
            (j > 0).then(|| self.uv[k - w]),
            (j + 1 < h).then(|| self.uv[k + w]),
        );
        ([dx[0], dy[0]], [dx[1], dy[1]])
    }

    fn composite(&mut self, rect: Rect) {
        let w = rect.w();
        for y in rect.y0..rect.y1 {
            let dst = &mut self.lin[y * self.width + rect.x0..y * self.width + rect.x1];
            let src = &self.acc[(y - rect.y0) * w..(y - rect.y0 + 1) * w];
            for (d, s) in dst.iter_mut().zip(src) {
                if s[0] > 0.0 {
                    *d = *d * (1.0 - s[0].min(1.0)) + s[1];
                }
            }
        }
    }

    #[inline(never)]
    fn draw_hand(&mut self, hand: &Hand, r: &[[f32; 3]; 3], c: [f64; 3], light: &LightEval) {
        if hand.height_mm >= c[2] - 1.0 {
            return;
        }
        // The hand's plane: z = height, axes along the table's x and y.
        let pose = PlanePose {
            oc: [
                0.0 - c[0] as f32,
                0.0 - c[1] as f32,
                (hand.height_mm - c[2]) as f32,
            ],
            eu: [1.0, 0.0, 0.0],
            ev: [0.0, 1.0, 0.0],
            n: [0.0, 0.0, 1.0],
        };
        let full = self.full();
        self.plane_coords(full, r, &pose);
        // Bounds from a coarse scan: the forearm can reach far outside the image.
        let reach = (HAND_BOUNDS[1].abs().max(HAND_BOUNDS[3]) + 100.0) * hand.scale;
        let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
        let step = 8;
        for y in (0..self.height).step_by(step) {
            for x in (0..self.width).step_by(step) {
                let [u, v] = self.uv[y * self.width + x];
                if !u.is_finite() {
                    continue;
                }
                let near = ((u as f64 - hand.x_mm).powi(2) + (v as f64 - hand.y_mm).powi(2)).sqrt()
                    < reach;
                // A coarse sample within 8 px (at most ~20 mm here) of the outline marks the box.
                if near && hand.sdf(u as f64, v as f64) < 25.0 {
                    x0 = x0.min(x);
                    y0 = y0.min(y);
                    x1 = x1.max(x);
                    y1 = y1.max(y);
                }
            }
        }
        if x0 == usize::MAX {
            return;
        }
        let rect = Rect {
            x0: x0.saturating_sub(step),
            y0: y0.saturating_sub(step),
            x1: (x1 + step + 1).min(self.width),
            y1: (y1 + step + 1).min(self.height),
        };
        let (sa, ca) = (hand.angle_deg - 90.0).to_radians().sin_cos();
        let k = 1.0 / hand.scale.max(0.05);
        let albedo = hand.albedo as f32;
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                let i = y * self.width + x;
                let [u, v] = self.uv[i];
                if !u.is_finite() {
                    continue;
                }
                let (du, dv) = self.derivatives(i, x, y, self.width, self.height);
                let px_mm = (du[0] * dv[1] - du[1] * dv[0]).abs().sqrt().max(1e-3);
                let dx = u as f64 - hand.x_mm;
                let dy = v as f64 - hand.y_mm;
                let lx = (ca * dx + sa * dy) * k;
                let ly = (-sa * dx + ca * dy) * k;
                let d = (crate::scene::hand_sdf(lx, ly) / k) as f32;
                let cov = (0.5 - d / px_mm).clamp(0.0, 1.0);
                if cov <= 0.0 {
                    continue;
                }
                // Rounded limbs look darker toward their outline.
                let shade = 0.72 + 0.28 * smooth(0.0, 12.0, -d);
                let col = albedo * shade * light.at(u, v);
                self.lin[i] = self.lin[i] * (1.0 - cov) + col * cov;
            }
        }
        let _ = c;
    }

    /// Draws a finger, pen or card over the frame: per pixel, the signed distance (mm) from
    /// the pixel's ray to the shape over the pixel's footprint there gives its coverage.
    #[inline(never)]
    fn draw_occluder(&mut self, scene: &Scene, occ: &Occluder, light: &LightEval) {
        let c = scene.placement.center();
        let rwc = scene.placement.world_from_camera();
        let caps: Vec<Capsule> = occ.capsules();
        let card = match occ {
            Occluder::Cover(k) => Some(*k),
            _ => None,
        };
        if let Some(k) = &card {
            if k.height_mm >= c[2] - 1.0 {
                return;
            }
        }
        // Bounds: the corners of each capsule's end balls' boxes, or of the card.
        let mut pts: Vec<[f64; 3]> = Vec::new();
        for k in &caps {
            for e in [k.a, k.b] {
                for s in 0..8 {
                    let f = |bit: usize| if s >> bit & 1 == 1 { k.r } else { -k.r };
                    pts.push([e[0] + f(0), e[1] + f(1), (e[2] + f(2)).max(0.0)]);
                }
            }
        }
        if let Some(k) = &card {
            let (sn, cs) = k.angle_deg.to_radians().sin_cos();
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let (lx, ly) = (0.5 * sx * k.size_mm[0], 0.5 * sy * k.size_mm[1]);
                pts.push([
                    k.center_mm[0] + cs * lx - sn * ly,
                    k.center_mm[1] + sn * lx + cs * ly,
                    k.height_mm,
                ]);
            }
        }
        let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
        let mut whole = false;
        for p in &pts {
            match scene.camera.project(scene.placement.to_camera(*p)) {
                Some([u, v]) => {
                    x0 = x0.min(u);
                    y0 = y0.min(v);
                    x1 = x1.max(u);
                    y1 = y1.max(v);
                }
                None => whole = true,
            }
        }
        let rect = if whole {
            Some(self.full())
        } else {
            self.clip(x0 - 3.0, y0 - 3.0, x1 + 3.0, y1 + 3.0)
        };
        let Some(rect) = rect else {
            return;
        };
        let inv_f = 1.0 / scene.camera.fx.max(1e-6);
        let albedo = occ.albedo() as f32;
        for y in rect.y0..rect.y1 {
            for x in rect.x0..rect.x1 {
                let i = y * self.width + x;
                let ray = self.rays[i];
                if !ray[0].is_finite() {
                    continue;
                }
                let (rx, ry) = (ray[0] as f64, ray[1] as f64);
                let d = crate::camera::mat_vec(&rwc, [rx, ry, 1.0]);
                if d[2] >= -1e-9 {
                    continue;
                }
                // The ray from the camera to the table; `t` is depth along the optical axis.
                let t_table = -c[2] / d[2];
                let e = [c[0] + d[0] * t_table, c[1] + d[1] * t_table, 0.0];
                // (signed distance mm, footprint mm, shade, table point under the hit)
                let mut best: Option<(f64, f64, f64, [f64; 2])> = None;
                for k in &caps {
                    let (d2, s, u) = seg_seg(c, e, k.a, k.b);
                    let sd = d2.sqrt() - k.r;
                    let px = (s * t_table * inv_f).max(1e-3);
                    if best.is_none_or(|b| sd / px < b.0 / b.1) {
                        let q = [
                            k.a[0] + u * (k.b[0] - k.a[0]),
                            k.a[1] + u * (k.b[1] - k.a[1]),
                        ];
                        // Rounded limbs look darker toward their outline.
                        let shade = 0.72 + 0.28 * smooth(0.0, k.r as f32, -sd as f32) as f64;
                        best = Some((sd, px, shade, q));
                    }
                }
                if let Some(k) = &card {
                    let t = (k.height_mm - c[2]) / d[2];
                    let q = [c[0] + d[0] * t, c[1] + d[1] * t];
                    let norm = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                    let px = (t * inv_f * norm / d[2].abs()).max(1e-3);
                    best = Some((k.sdf(q[0], q[1]), px, 1.0, q));
                }
                let Some((sd, px, shade, q)) = best else {
                    continue;
                };
                let cov = (0.5 - sd / px).clamp(0.0, 1.0) as f32;
                if cov <= 0.0 {
                    continue;
                }
                let col = albedo * shade as f32 * light.at(q[0] as f32, q[1] as f32);
                self.lin[i] = self.lin[i] * (1.0 - cov) + col * cov;
            }
        }
    }

    #[inline(never)]
    fn blur(&mut self, sigma: f32) {
        let radius = (3.0 * sigma).ceil() as usize;
        let mut kernel = [0f32; 64];
        let radius = radius.min(31);
        let mut sum = 0.0;
        for (i, k) in kernel.iter_mut().enumerate().take(2 * radius + 1) {
            let x = i as f32 - radius as f32;
            *k = (-x * x / (2.0 * sigma * sigma)).exp();
            sum += *k;
        }
        for k in kernel.iter_mut() {
            *k /= sum;
        }
        let kernel = &kernel[..2 * radius + 1];
        let (w, h) = (self.width, self.height);
        for y in 0..h {
            let src = &self.lin[y * w..(y + 1) * w];
            let dst = &mut self.tmp[y * w..(y + 1) * w];
            for (x, d) in dst.iter_mut().enumerate() {
                let mut acc = 0.0;
                if x >= radius && x + radius < w {
                    for (k, s) in kernel.iter().zip(&src[x - radius..=x + radius]) {
                        acc += k * s;
                    }
                } else {
                    for (t, k) in kernel.iter().enumerate() {
                        let xx = (x + t).saturating_sub(radius).min(w - 1);
                        acc += k * src[xx];
                    }
                }
                *d = acc;
            }
        }
        // Vertical pass row by row so the inner loop runs along contiguous memory.
        for y in 0..h {
            let dst = &mut self.lin[y * w..(y + 1) * w];
            dst.fill(0.0);
            for (t, k) in kernel.iter().enumerate() {
                let yy = (y + t).saturating_sub(radius).min(h - 1);
                let src = &self.tmp[yy * w..(yy + 1) * w];
                for (d, s) in dst.iter_mut().zip(src) {
                    *d += k * s;
                }
            }
        }
    }

    #[inline(never)]
    fn expose(&mut self, l: &Lighting, noise: bool, seed: u64) {
        let gain = l.gain as f32;
        let vig = l.vignetting.clamp(0.0, 1.0) as f32;
        let inv_fw = 1.0 / l.full_well_e.max(1.0) as f32;
        let read = (l.read_noise_e.max(0.0) as f32 * inv_fw).powi(2);
        let mut rng = Rng::new(mix(seed ^ 0x005e_ed0f_5e45));
        let steps = LUT_STEPS as f32;
        for ((o, &v), &q) in self.out.iter_mut().zip(&self.lin).zip(&self.falloff) {
            let mut s = v * gain * (1.0 - vig * (1.0 - q));
            if noise {
                let sd = (s.max(0.0) * inv_fw + read).sqrt();
                s += sd * rng.normal_fast();
            }
            let idx = (s * steps + 0.5).clamp(0.0, steps) as usize;
            *o = self.lut[idx];
        }
    }
}

fn to_f32(m: &Mat3) -> [[f32; 3]; 3] {
    m.map(|row| row.map(|v| v as f32))
}

#[inline]
fn rot(r: &[[f32; 3]; 3], ray: &[f32; 2]) -> [f32; 3] {
    // The ray is (x, y, 1) in the camera frame.
    [
        r[0][0] * ray[0] + r[0][1] * ray[1] + r[0][2],
        r[1][0] * ray[0] + r[1][1] * ray[1] + r[1][2],
        r[2][0] * ray[0] + r[2][1] * ray[1] + r[2][2],
    ]
}

#[inline]
fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Ground truth of every tag of `scene` (what [`Renderer::render`] returns), without
/// rendering.
#[inline(never)]
pub fn truth(scene: &Scene) -> FrameTruth {
    let rcw = scene.placement.camera_from_world();
    let c = scene.placement.center();
    let tags = scene
        .tags
        .iter()
        .map(|t| {
            let rwt = t.world_from_tag();
            let o = t.center_at(0.0);
            let r = mat_mul(&rcw, &rwt);
            let tc = mat_vec(&rcw, [o[0] - c[0], o[1] - c[1], o[2] - c[2]]);
            let h = t.size_mm / 2.0;
            let corners = [[-h, h], [h, h], [h, -h], [-h, -h]].map(|[u, v]| {
                let p = mat_vec(&r, [u, v, 0.0]);
                scene
                    .camera
                    .project([p[0] + tc[0], p[1] + tc[1], p[2] + tc[2]])
                    .unwrap_or([f64::NAN, f64::NAN])
            });
            TagTruth {
                id: t.id,
                corners,
                r,
                t: tc,
                planar: Planar {
                    x_mm: t.x_mm,
                    y_mm: t.y_mm,
                    theta_deg: t.theta_deg,
                },
                visible: visible_fraction(scene, t),
                contrast: contrast(scene, t, tc),
                size_mm: t.size_mm,
            }
        })
        .collect();
    FrameTruth { tags }
}

/// Grey levels between paper and ink at the centre of `t`, noise-free.
fn contrast(scene: &Scene, t: &TagPlacement, tc: [f64; 3]) -> f64 {
    let l = &scene.lighting;
    let e = l.irradiance(t.x_mm, t.y_mm);
    let r2 = if tc[2] > 0.0 {
        (tc[0] * tc[0] + tc[1] * tc[1]) / (tc[2] * tc[2])
    } else {
        0.0
    };
    let vig = 1.0 - l.vignetting.clamp(0.0, 1.0) * (1.0 - 1.0 / (1.0 + r2).powi(2));
    let n_z = t.world_from_tag()[2][2].abs();
    let k = l.gain * vig * e * (0.3 + 0.7 * n_z);
    let r = &scene.response;
    let level = |s: f64| r.level(s).round().clamp(0.0, 255.0);
    let shine = scene.gloss.map_or(0.0, |g| {
        g.at(t.x_mm, t.y_mm) * PAPER_ALBEDO as f64 * l.gain * vig
    });
    level(k * PAPER_ALBEDO as f64 + shine) - level(k * t.ink.albedo() as f64 + shine)
}

/// Fraction of the outer square of `t` that the camera sees (12 x 12 sample points).
fn visible_fraction(scene: &Scene, t: &TagPlacement) -> f64 {
    const N: usize = 12;
    let c = scene.placement.center();
    let h = t.size_mm / 2.0;
    let (w, hgt) = (scene.camera.width as f64, scene.camera.height as f64);
    let mut seen = 0;
    for j in 0..N {
        for i in 0..N {
            let u = -h + (i as f64 + 0.5) * 2.0 * h / N as f64;
            let v = -h + (j as f64 + 0.5) * 2.0 * h / N as f64;
            let p = t.to_world([u, v, 0.0]);
            let in_image = scene
                .camera
                .project(scene.placement.to_camera(p))
                .is_some_and(|[x, y]| x >= -0.5 && y >= -0.5 && x <= w - 0.5 && y <= hgt - 0.5);
            if !in_image {
                continue;
            }
            let covered_by_hand = scene.hand_hides(p) || scene.occluder_hides(p);
            let covered_by_tag = scene.tags.iter().any(|o| {
                if std::ptr::eq(o, t) {
                    return false;
                }
                segment_hits_paper(c, p, o)
            });
            if !covered_by_hand && !covered_by_tag {
                seen += 1;
            }
        }
    }
    seen as f64 / (N * N) as f64
}

/// Whether the segment from camera centre `c` to point `p` passes through the paper of `o`
/// before reaching `p`.
pub(crate) fn segment_hits_paper(c: [f64; 3], p: [f64; 3], o: &TagPlacement) -> bool {
    let r = o.world_from_tag();
    let n = [r[0][2], r[1][2], r[2][2]];
    let oc = o.center_at(0.0);
    let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    let den = n[0] * d[0] + n[1] * d[1] + n[2] * d[2];
    if den.abs() < 1e-12 {
        return false;
    }
    let s = (n[0] * (oc[0] - c[0]) + n[1] * (oc[1] - c[1]) + n[2] * (oc[2] - c[2])) / den;
    if !(s > 0.0 && s < 1.0 - 1e-6) {
        return false;
    }
    let q = [
        c[0] + s * d[0] - oc[0],
        c[1] + s * d[1] - oc[1],
        c[2] + s * d[2] - oc[2],
    ];
    let u = q[0] * r[0][0] + q[1] * r[1][0] + q[2] * r[2][0];
    let v = q[0] * r[0][1] + q[1] * r[1][1] + q[2] * r[2][1];
    let half = PAPER_HALF_FRACTION * o.size_mm;
    u.abs() <= half && v.abs() <= half
}
