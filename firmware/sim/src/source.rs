//! A frame source backed by the renderer: the virtual camera that the tracker, the demo and
//! the end-to-end tests read like a webcam.

use crate::render::{FrameTruth, Renderer};
use crate::rng::mix;
use crate::scene::Scene;
use crate::SimError;
use trax_model::source::{Frame, FrameSource};
use trax_model::view::GrayView;

/// Changes the scene before frame `index` is rendered (animation, scripted players).
pub type Script = Box<dyn FnMut(u64, &mut Scene) + Send>;

/// Renders a scene per frame, with synthetic monotonic timestamps `index * 1e6 / fps` us.
pub struct SimSource {
    renderer: Renderer,
    scene: Scene,
    script: Option<Script>,
    fps: f64,
    seed: u64,
    index: u64,
    limit: Option<u64>,
    truth: FrameTruth,
}

impl SimSource {
    /// A source rendering `scene` at 30 fps; frame `k`'s noise comes from `seed` and `k`.
    pub fn new(scene: Scene, seed: u64) -> Result<SimSource, SimError> {
        scene.validate()?;
        Ok(SimSource {
            renderer: Renderer::new(scene.camera.width, scene.camera.height)?,
            scene,
            script: None,
            fps: 30.0,
            seed,
            index: 0,
            limit: None,
            truth: FrameTruth::default(),
        })
    }

    /// Sets the frame rate (1..=1000 fps), which spaces the timestamps.
    pub fn with_fps(mut self, fps: f64) -> Result<SimSource, SimError> {
        if !(fps.is_finite() && (1.0..=1000.0).contains(&fps)) {
            return Err(SimError::BadCamera(format!(
                "frame rate {fps} fps must be 1..=1000"
            )));
        }
        self.fps = fps;
        Ok(self)
    }

    /// Calls `script(index, &mut scene)` before each frame is rendered.
    pub fn with_script(mut self, script: Script) -> SimSource {
        self.script = Some(script);
        self
    }

    /// Ends the stream after `frames` frames (`next_frame` then returns `Ok(None)`).
    pub fn with_limit(mut self, frames: u64) -> SimSource {
        self.limit = Some(frames);
        self
    }

    /// The scene, to change it before the next frame.
    pub fn scene_mut(&mut self) -> &mut Scene {
        &mut self.scene
    }

    /// The scene as it will be (or was last) rendered.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Ground truth of the last frame returned (empty before the first).
    pub fn last_truth(&self) -> &FrameTruth {
        &self.truth
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        self.fps
    }

    /// Index of the next frame to render.
    pub fn next_index(&self) -> u64 {
        self.index
    }
}

impl FrameSource for SimSource {
    type Error = SimError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SimError> {
        if self.limit.is_some_and(|l| self.index >= l) {
            return Ok(None);
        }
        let k = self.index;
        if let Some(script) = self.script.as_mut() {
            script(k, &mut self.scene);
        }
        self.truth = self.renderer.render(&self.scene, mix(self.seed ^ mix(k)))?;
        self.index += 1;
        let (w, h) = (self.renderer.width(), self.renderer.height());
        let view = GrayView::grey(self.renderer.pixels(), w, h).map_err(|_| SimError::BadSize {
            width: w,
            height: h,
        })?;
        Ok(Some(Frame {
            view,
            timestamp_us: (k as f64 * 1e6 / self.fps).round() as u64,
            sequence: k,
        }))
    }

    fn size(&self) -> (usize, usize) {
        (self.renderer.width(), self.renderer.height())
    }
}
