//! The textured benchmark frames (issue 29): the tuning frames' tags, cameras and light on
//! busy tables, with hands and fingers over them, to measure what a frame costs a detector
//! when the table is not friendly.
//!
//! A frame is drawn from its seed as follows. First a [`Domain::scene`] of 16 tags, exactly as
//! the tracker's randomised tuning frames draw it (lens, camera pose, tag poses, inks, tone
//! curve, exposure, noise, vignetting, defocus, JPEG, gloss; the lighting scenario's light).
//! Then, from a generator of its own: the table, one of [`Surface::TEXTURED`] (oak planks,
//! corrugated cardboard, a printed tablecloth, newspaper) or, for
//! [`Scenario::DarkBackground`], one of [`Surface::TEXTURED_DARK`] (walnut, a dark printed
//! tablecloth), with a texture seed; 0-3 fingertips with their hands and forearms (60 % of
//! them on or at the edge of a tag, the rest on bare table); with probability 0.4 a flat hand
//! hovering 20-150 mm up, over a tag or anywhere in view. The detector is given
//! [`Domain::nominal_camera`], as the tuning frames give it.
//!
//! Two seed sets, written down before either was first run: [`TexturedSet::Tuning`] to tune
//! on, [`TexturedSet::HeldOut`] for reporting only. Their seeds lie above 2^62, far from
//! every other seed set of the project (all below 2^50), so no frame repeats another set's
//! camera and tags.

use crate::camera::Camera;
use crate::domain::Domain;
use crate::occluder::{Finger, Occluder};
use crate::rng::{mix, Rng};
use crate::scene::{pixel_on_table, Hand, Scenario, Scene, Surface};
use crate::SimError;

/// Frame width of the textured set, pixels.
pub const WIDTH: usize = 640;
/// Frame height of the textured set, pixels.
pub const HEIGHT: usize = 480;
/// Tags in each frame.
pub const TAGS: usize = 16;

/// Which seeds textured frames are drawn from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TexturedSet {
    /// Frames to tune on.
    Tuning,
    /// Frames kept out of tuning: for reporting only.
    HeldOut,
}

impl TexturedSet {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            TexturedSet::Tuning => "tuning",
            TexturedSet::HeldOut => "held_out",
        }
    }

    /// Parses [`TexturedSet::name`].
    pub fn from_name(name: &str) -> Option<TexturedSet> {
        match name {
            "tuning" => Some(TexturedSet::Tuning),
            "held_out" => Some(TexturedSet::HeldOut),
            _ => None,
        }
    }
}

/// The seed of frame `k` of `scenario` in `set`. Tuning seeds are
/// `0x7E00_0000_0000_0000 + 7_919 k + 1_000_003 s`, held-out seeds
/// `0x7F00_0000_0000_0000 + 15_485_867 k + 2_750_161 s` (s the scenario's index in
/// [`Scenario::ALL`]): the two never meet for k below 10^9.
pub fn seed(set: TexturedSet, scenario: Scenario, k: u64) -> u64 {
    let s = scenario as u64;
    match set {
        TexturedSet::Tuning => 0x7E00_0000_0000_0000 + k * 7_919 + s * 1_000_003,
        TexturedSet::HeldOut => 0x7F00_0000_0000_0000 + k * 15_485_867 + s * 2_750_161,
    }
}

/// The textured frame of `seed` under `scenario` ([`WIDTH`] x [`HEIGHT`], [`TAGS`] tags) and
/// the lens as a rough calibration knows it (give that to the detector). Render it with the
/// same seed for the noise. The same arguments give the same scene.
pub fn scene(scenario: Scenario, seed: u64) -> Result<(Scene, Camera), SimError> {
    let domain = Domain::default();
    let mut scene = domain.scene(seed, scenario, TAGS, WIDTH, HEIGHT)?;
    let nominal = domain.nominal_camera(&scene, seed);
    let mut rng = Rng::new(mix(seed ^ 0x007e_c57a_b1e5));
    scene.surface = if scenario == Scenario::DarkBackground {
        Surface::TEXTURED_DARK[(rng.next_u64() % 2) as usize]
    } else {
        Surface::TEXTURED[(rng.next_u64() % 4) as usize]
    };
    scene.texture_seed = rng.next_u64();
    let cam = scene.camera;
    let in_view = |rng: &mut Rng| {
        let u = rng.range(0.0, (cam.width - 1) as f64);
        let v = rng.range(0.0, (cam.height - 1) as f64);
        pixel_on_table(&cam, &scene.placement, u, v)
    };
    let skin = |rng: &mut Rng| rng.range(0.15, 0.55);
    for _ in 0..rng.next_u64() % 4 {
        let at_tag = rng.f64() < 0.6;
        let tip = if at_tag {
            let t = &scene.tags[(rng.next_u64() % scene.tags.len() as u64) as usize];
            // On the tag or just past its edge: up to 36 mm from its centre.
            let (a, r) = (rng.range(0.0, 360.0_f64).to_radians(), rng.range(0.0, 36.0));
            Some([t.x_mm + r * a.cos(), t.y_mm + r * a.sin()])
        } else {
            in_view(&mut rng)
        };
        let Some(tip) = tip else { continue };
        let mut f = Finger::new(tip, rng.range(-180.0, 180.0));
        f.width_mm = rng.range(14.0, 20.0);
        f.length_mm = rng.range(60.0, 90.0);
        f.pitch_deg = rng.range(15.0, 45.0);
        f.lift_mm = if rng.f64() < 0.5 {
            0.0
        } else {
            rng.range(0.0, 25.0)
        };
        f.albedo = skin(&mut rng);
        if f.validate().is_ok() {
            scene.occluders.push(Occluder::Finger(f));
        }
    }
    if rng.f64() < 0.4 {
        let over_tag = rng.f64() < 0.5;
        let at = if over_tag {
            let t = &scene.tags[(rng.next_u64() % scene.tags.len() as u64) as usize];
            Some([
                t.x_mm + rng.range(-50.0, 50.0),
                t.y_mm + rng.range(-50.0, 50.0),
            ])
        } else {
            in_view(&mut rng)
        };
        if let Some([x, y]) = at {
            let mut h = Hand::new(x, y, rng.range(-180.0, 180.0));
            h.scale = rng.range(0.85, 1.15);
            h.height_mm = rng.range(20.0, 150.0);
            h.albedo = skin(&mut rng);
            scene.hands.push(h);
        }
    }
    Ok((scene, nominal))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_gives_the_same_frame_and_the_sets_do_not_meet() {
        for s in Scenario::ALL {
            let a = scene(s, seed(TexturedSet::Tuning, s, 3)).expect("scene");
            let b = scene(s, seed(TexturedSet::Tuning, s, 3)).expect("scene");
            assert_eq!(a, b);
            let dark = s == Scenario::DarkBackground;
            let list: &[Surface] = if dark {
                &Surface::TEXTURED_DARK
            } else {
                &Surface::TEXTURED
            };
            assert!(list.contains(&a.0.surface), "{s:?} {:?}", a.0.surface);
            assert_eq!(a.0.tags.len(), TAGS);
        }
        let tuning: Vec<u64> = (0..1000)
            .flat_map(|k| Scenario::ALL.map(|s| seed(TexturedSet::Tuning, s, k)))
            .collect();
        assert!((0..1000)
            .flat_map(|k| Scenario::ALL.map(|s| seed(TexturedSet::HeldOut, s, k)))
            .all(|h| !tuning.contains(&h)));
    }
}
