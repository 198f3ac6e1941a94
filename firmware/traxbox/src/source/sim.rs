//! The simulator as the daemon's camera (`--source sim[:SCENARIO]`).
//!
//! There is one sim-as-camera type, [`trax_sim::SimSource`], which the demo's virtual box
//! uses as well; this module only builds it from the daemon's options (scenario, frame rate,
//! seed), gives the profile its exact lens, and paces it in wall time as a camera would be.

use std::time::{Duration, Instant};
use trax_sim::{Scenario, Scene, SimSource, UnknownScenario};

/// Frames of the scripted move: the last track tag travels 120 mm and back in this many.
pub const SWEEP_FRAMES: u64 = 240;

/// How far the scripted track tag travels from its resting place, in mm.
pub const SWEEP_MM: f64 = 120.0;

/// Why the simulator cannot be opened or cannot render a frame. Both stop the loop.
#[derive(Debug, thiserror::Error)]
pub enum SimCameraError {
    /// `--source sim:NAME` names no scenario; the message lists the valid names.
    #[error("--source sim:{name}: {error}")]
    Scenario {
        /// The name given.
        name: String,
        /// The simulator's answer, which lists the valid names.
        error: UnknownScenario,
    },
    /// The simulator refused the scene or the frame rate, or a frame failed to render.
    #[error("simulator: {0}")]
    Simulator(trax_sim::SimError),
}

impl From<trax_sim::SimError> for SimCameraError {
    fn from(e: trax_sim::SimError) -> SimCameraError {
        SimCameraError::Simulator(e)
    }
}

/// The default board scene of `scenario` (default `indirect`: 3 board tags, the start tag and
/// 12 track tags) at `fps` with noise seed `seed`, with the last track tag pushed slowly to
/// and fro ([`SWEEP_MM`] over [`SWEEP_FRAMES`]) so that the stream changes as it would while
/// a player moves a piece.
pub fn open(scenario: Option<&str>, fps: u32, seed: u64) -> Result<SimSource, SimCameraError> {
    let sc = match scenario {
        None => Scenario::Indirect,
        Some(name) => Scenario::from_name(name).map_err(|error| SimCameraError::Scenario {
            name: name.to_string(),
            error,
        })?,
    };
    let scene = Scene::board_default(sc);
    let start = scene.tags.last().map(|t| t.x_mm).unwrap_or(0.0);
    let script: trax_sim::source::Script = Box::new(move |k, scene: &mut Scene| {
        let phase = (k % SWEEP_FRAMES) as f64 / SWEEP_FRAMES as f64;
        let offset = SWEEP_MM * (1.0 - (2.0 * phase - 1.0).abs());
        if let Some(t) = scene.tags.last_mut() {
            t.x_mm = start + offset - SWEEP_MM / 2.0;
        }
    });
    Ok(SimSource::new(scene, seed)?
        .with_fps(fps as f64)?
        .with_script(script))
}

/// Writes the virtual camera's exact calibration into `camera` unless it already has
/// measured intrinsics (a real camera is calibrated; the simulator knows its lens).
pub fn calibrate(sim: &SimSource, camera: &mut board_config::Camera) {
    if camera.intrinsics.is_some() {
        return;
    }
    let c = &sim.scene().camera;
    camera.intrinsics = Some(board_config::Intrinsics {
        fx: c.fx,
        fy: c.fy,
        cx: c.cx,
        cy: c.cy,
    });
    camera.distortion = c.dist;
}

/// Wall-clock pacing for a simulator: frame `k` is handed out no earlier than `k / fps`
/// seconds after the start, as a camera would deliver it (so a pty or serial sink sees the
/// real frame rate; tests that want speed do not pace).
#[derive(Debug, Clone, Copy)]
pub struct Pace {
    start: Instant,
}

impl Pace {
    /// Pacing that starts now.
    pub fn start_now() -> Pace {
        Pace {
            start: Instant::now(),
        }
    }

    /// Sleeps until `sim`'s next frame is due (returns at once when it is late).
    pub fn wait(&self, sim: &SimSource) {
        let due = Duration::from_secs_f64(sim.next_index() as f64 / sim.fps());
        if let Some(wait) = due.checked_sub(self.start.elapsed()) {
            std::thread::sleep(wait);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trax_tracker::source::FrameSource;

    #[test]
    fn board_scene_sweeps_the_last_track_tag() {
        let mut sim = open(None, 30, 1).unwrap();
        assert_eq!(sim.size(), (640, 480));
        assert_eq!(sim.fps(), 30.0);
        let rest = Scene::board_default(Scenario::Indirect)
            .tags
            .last()
            .unwrap()
            .x_mm;
        sim.next_frame().unwrap().unwrap();
        // Frame 0 is at the sweep's start, 60 mm short of the resting place.
        let x0 = sim.scene().tags.last().unwrap().x_mm;
        assert!((x0 - (rest - 60.0)).abs() < 1e-9, "{x0} vs {rest}");
        for _ in 1..=SWEEP_FRAMES / 2 {
            sim.next_frame().unwrap().unwrap();
        }
        // Half a sweep later it is 60 mm beyond it.
        let x = sim.scene().tags.last().unwrap().x_mm;
        assert!((x - (rest + 60.0)).abs() < 1e-9, "{x} vs {rest}");
    }

    #[test]
    fn unknown_scenario_and_bad_rate_are_named() {
        let e = open(Some("disco"), 30, 1).err().unwrap();
        let text = e.to_string();
        assert!(
            text.starts_with("--source sim:disco: unknown scenario \"disco\"")
                && text.contains("indirect"),
            "{text}"
        );
        let e = open(None, 5000, 1).err().unwrap();
        assert!(matches!(e, SimCameraError::Simulator(_)), "{e:?}");
        assert_eq!(
            e.to_string(),
            "simulator: bad camera: frame rate 5000 fps must be 1..=1000"
        );
    }

    #[test]
    fn calibrate_fills_the_lens_only_when_missing() {
        let sim = open(None, 30, 1).unwrap();
        let mut cam = board_config::Camera::default();
        assert!(cam.intrinsics.is_none());
        calibrate(&sim, &mut cam);
        let k = cam.intrinsics.unwrap();
        let c = &sim.scene().camera;
        assert_eq!((k.fx, k.cy, cam.distortion), (c.fx, c.cy, c.dist));
        let mut measured = board_config::Camera {
            intrinsics: Some(board_config::Intrinsics {
                fx: 1.0,
                fy: 2.0,
                cx: 3.0,
                cy: 4.0,
            }),
            ..board_config::Camera::default()
        };
        calibrate(&sim, &mut measured);
        assert_eq!(measured.intrinsics.unwrap().fx, 1.0);
    }
}
