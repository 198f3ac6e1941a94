//! Domain randomisation: a seed in, a scene whose camera, light and response vary the way
//! players' webcams and rooms do, out.
//!
//! The reference scenes ([`Scene::random`]) share the tracker's assumptions: a pure 2.2
//! gamma, a known lens, one exposure per scenario. Tuning on those alone overfits, so
//! [`Domain::scene`] draws, per seed: the lens (focal length, principal point, barrel
//! distortion up to k1 = -0.3), the tone curve (gamma 1.8-2.6, sRGB, Rec.709 with its
//! linear toe), black level, auto-exposure level, shot and read noise, vignetting, defocus,
//! MJPEG-like block artefacts and glossy highlights; each scenario keeps its character
//! (the dim scenario puts paper at grey 25-50 with heavy noise). [`Domain::nominal_camera`]
//! gives the lens as a rough calibration would know it (1-2 % off).

use crate::camera::{Camera, DEFAULT_DIST};
use crate::response::{Response, ToneCurve};
use crate::rng::{mix, Rng};
use crate::scene::{Gloss, Scenario, Scene, PAPER_ALBEDO};
use crate::SimError;

/// How widely each property is drawn; [`Domain::default`] is the project's test domain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain {
    /// Focal length range at 640 px width, pixels (scaled with the width).
    pub focal_px: [f64; 2],
    /// Largest offset of the principal point from the image centre, pixels.
    pub principal_offset_px: f64,
    /// Range of the radial coefficient k1 (barrel is negative).
    pub k1: [f64; 2],
    /// Range of the defocus blur sigma, pixels.
    pub defocus_px: [f64; 2],
    /// Range of the vignetting strength (0 = none, 1 = full cos^4).
    pub vignetting: [f64; 2],
    /// Chance that the frame goes through an MJPEG-like quantisation.
    pub jpeg_chance: f64,
    /// Range of that quantisation's quality.
    pub jpeg_quality: [u8; 2],
    /// Chance of a glossy highlight over part of the table.
    pub gloss_chance: f64,
    /// Relative error of the nominal focal lengths and principal point (1-2 % in practice).
    pub calibration_error: f64,
    /// Range of the grey level auto exposure puts lit paper at in dim scenes (28-48: a
    /// living room at night; lower is a room darker than the box is tuned for).
    pub dim_paper: [f64; 2],
}

impl Default for Domain {
    fn default() -> Self {
        Domain {
            focal_px: [470.0, 680.0],
            principal_offset_px: 16.0,
            k1: [-0.30, 0.0],
            defocus_px: [0.3, 1.2],
            vignetting: [0.0, 0.5],
            jpeg_chance: 0.4,
            jpeg_quality: [55, 92],
            gloss_chance: 0.25,
            calibration_error: 0.015,
            dim_paper: [28.0, 48.0],
        }
    }
}

impl Domain {
    /// A random scene of `n_tags` tags under `scenario`, with this domain's variations drawn
    /// from `seed`. The same arguments give the same scene.
    pub fn scene(
        &self,
        seed: u64,
        scenario: Scenario,
        n_tags: usize,
        width: usize,
        height: usize,
    ) -> Result<Scene, SimError> {
        let mut rng = Rng::new(mix(seed ^ 0xd0_4a1e));
        let camera = self.camera(&mut rng, width, height);
        let mut scene = Scene::random_with_camera(seed, scenario, n_tags, camera)?;
        self.light(&mut rng, &mut scene);
        Ok(scene)
    }

    /// The camera of a scene drawn by [`Domain::scene`] as a rough calibration knows it: the
    /// focal lengths and principal point off by up to [`Domain::calibration_error`], the
    /// distortion off by as much relatively.
    pub fn nominal_camera(&self, scene: &Scene, seed: u64) -> Camera {
        let mut rng = Rng::new(mix(seed ^ 0xca11_b8a7));
        let e = self.calibration_error.abs();
        let mut c = scene.camera;
        c.fx *= 1.0 + rng.range(-e, e);
        c.fy *= 1.0 + rng.range(-e, e);
        c.cx += rng.range(-e, e) * c.width as f64 * 0.5;
        c.cy += rng.range(-e, e) * c.height as f64 * 0.5;
        for d in c.dist.iter_mut() {
            *d *= 1.0 + rng.range(-4.0 * e, 4.0 * e);
        }
        c
    }

    /// A lens drawn from this domain for a `width` x `height` camera, as [`Domain::scene`]
    /// draws it: for scenes laid out by hand (a game set), placed afterwards.
    pub fn lens(&self, seed: u64, width: usize, height: usize) -> Camera {
        let mut rng = Rng::new(mix(seed ^ 0x1e75));
        self.camera(&mut rng, width, height)
    }

    /// Lights `scene` as [`Domain::scene`] would: the scenario's light laid out for the
    /// scene's own camera and placement (the hot spot on one of its tags), then this
    /// domain's tone curve, exposure, noise, vignetting and gloss, all drawn from `seed`.
    pub fn light_scene(&self, seed: u64, scene: &mut Scene) {
        let mut rng = Rng::new(mix(seed ^ 0x119b7));
        let spot = if scene.tags.is_empty() {
            scene.placement.target_mm
        } else {
            let t = &scene.tags[(rng.next_u64() % scene.tags.len() as u64) as usize];
            [t.x_mm, t.y_mm]
        };
        let extent = crate::scene::view_extent(&scene.camera, &scene.placement);
        scene.lighting = crate::scene::Lighting::for_scenario(
            scene.scenario,
            scene.placement.target_mm,
            extent,
            spot,
            rng.next_u64(),
        );
        self.light(&mut rng, scene);
    }

    fn camera(&self, rng: &mut Rng, width: usize, height: usize) -> Camera {
        let mut c = Camera::with_size(width, height);
        let s = width as f64 / 640.0;
        let f = rng.range(self.focal_px[0], self.focal_px[1]) * s;
        // Square pixels give or take a little.
        c.fx = f;
        c.fy = f * rng.range(0.995, 1.005);
        c.cx += rng.range(-1.0, 1.0) * self.principal_offset_px * s;
        c.cy += rng.range(-1.0, 1.0) * self.principal_offset_px * s;
        let k1 = rng.range(self.k1[0], self.k1[1]);
        c.dist = [
            k1,
            -0.25 * k1 * k1 + rng.range(-0.01, 0.01),
            DEFAULT_DIST[2] * rng.range(-2.0, 2.0),
            DEFAULT_DIST[3] * rng.range(-2.0, 2.0),
            0.0,
        ];
        c
    }

    fn light(&self, rng: &mut Rng, scene: &mut Scene) {
        let tone = match rng.next_u64() % 4 {
            0 => ToneCurve::Srgb,
            1 => ToneCurve::Rec709,
            _ => ToneCurve::Gamma(rng.range(1.8, 2.6)),
        };
        let jpeg = rng.f64() < self.jpeg_chance;
        let q = rng.range(self.jpeg_quality[0] as f64, self.jpeg_quality[1] as f64);
        scene.response = Response {
            tone,
            black_level: rng.range(0.0, 12.0),
            jpeg_quality: if jpeg { q.round() as u8 } else { 0 },
        };
        scene.defocus_px = rng.range(self.defocus_px[0], self.defocus_px[1]);
        scene.exposure_ms = rng.range(8.0, 33.0);
        let l = &mut scene.lighting;
        l.vignetting = rng.range(self.vignetting[0], self.vignetting[1]);
        l.full_well_e = rng.range(4000.0, 12000.0);
        l.read_noise_e = rng.range(2.0, 6.0);
        // Auto exposure: the level the camera puts lit paper at, in delivered grey levels.
        let (paper_lo, paper_hi) = match scene.scenario {
            Scenario::Dim => (self.dim_paper[0], self.dim_paper[1]),
            Scenario::DarkBackground => (170.0, 240.0),
            Scenario::DirectSpot => (90.0, 150.0),
            Scenario::HalfShadow => {
                if let Some(s) = l.shadow.as_mut() {
                    s.dark = rng.range(0.2, 0.35);
                    s.penumbra_mm = rng.range(0.5, 4.0);
                }
                (140.0, 220.0)
            }
            Scenario::Gradient => {
                if let Some(g) = l.gradient.as_mut() {
                    g.from = rng.range(0.12, 0.2);
                }
                (90.0, 160.0)
            }
            Scenario::Indirect => (100.0, 200.0),
        };
        let level = rng.range(paper_lo, paper_hi);
        let b = scene.response.black_level;
        let s_paper = tone.decode(((level - b) / (255.0 - b)).clamp(0.0, 1.0));
        let ambient = l.ambient.max(1e-3);
        l.gain = s_paper / (PAPER_ALBEDO as f64 * ambient);
        if scene.scenario == Scenario::Dim {
            // A living room at night, high analogue gain: the full well that gives lit paper
            // a noise of 2-4 grey levels (shot noise; read noise adds a little).
            let sigma_levels = rng.range(2.0, 4.0);
            let slope = (scene.response.level(s_paper * 1.01) - scene.response.level(s_paper))
                / (0.01 * s_paper);
            let sigma_s = sigma_levels / slope.max(1e-6);
            l.full_well_e = (s_paper / (sigma_s * sigma_s)).clamp(50.0, 20000.0);
            l.read_noise_e = rng.range(0.5, 2.0);
        }
        // A highlight sits near a tag; a table without tags has none.
        if rng.f64() < self.gloss_chance && !scene.tags.is_empty() {
            let t = &scene.tags[(rng.next_u64() % scene.tags.len() as u64) as usize];
            scene.gloss = Some(Gloss {
                center_mm: [
                    t.x_mm + rng.range(-30.0, 30.0),
                    t.y_mm + rng.range(-30.0, 30.0),
                ],
                sigma_mm: rng.range(15.0, 40.0),
                peak: rng.range(0.15, 0.6),
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_scene_puts_the_spot_on_a_tag_of_the_scene_and_repeats_for_a_seed() {
        let mut a = Scene::board_default(Scenario::DirectSpot);
        a.camera = Domain::default().lens(7, 640, 480);
        let mut b = a.clone();
        Domain::default().light_scene(7, &mut a);
        Domain::default().light_scene(7, &mut b);
        assert_eq!(a, b);
        let spot = a.lighting.spot.expect("direct_spot has a hot spot");
        assert!(
            a.tags
                .iter()
                .any(|t| t.x_mm == spot.center_mm[0] && t.y_mm == spot.center_mm[1]),
            "spot at {:?}",
            spot.center_mm
        );
        // The lens stays within the domain's focal range.
        assert!((470.0..=680.0).contains(&a.camera.fx), "{}", a.camera.fx);
    }
}
