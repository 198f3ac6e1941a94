//! Checks the end-to-end tests share: what the default board scene must look like when it
//! reaches the host, whatever carried it (a pty, TCP).

/// The board corners of `Scene::board_default` in board coordinates (mm): the upper-left,
/// upper-right, lower-right and lower-left board tags of a 420 x 300 mm board.
pub const DEFAULT_BOARD_MM: [[f64; 2]; 4] =
    [[0.0, 0.0], [420.0, 0.0], [420.0, 300.0], [0.0, 300.0]];

/// The largest distance (mm) between a Board message's corners and [`DEFAULT_BOARD_MM`].
pub fn board_error_mm(board: &trax_wire::Board) -> f64 {
    board
        .corners
        .iter()
        .zip(DEFAULT_BOARD_MM)
        .map(|(c, e)| {
            let [x, y] = trax_model::board::from_tenth_mm(*c).map(f64::from);
            (x - e[0]).hypot(y - e[1])
        })
        .fold(0.0, f64::max)
}

/// Sets `profile`'s camera intrinsics and distortion to `camera`'s, the lens the simulator
/// renders with: a perfect calibration, so that a test measures the tracker, not a
/// calibration error.
pub fn set_exact_lens(profile: &mut board_config::Profile, camera: &trax_sim::Camera) {
    profile.camera.intrinsics = Some(board_config::Intrinsics {
        fx: camera.fx,
        fy: camera.fy,
        cx: camera.cx,
        cy: camera.cy,
    });
    profile.camera.distortion = camera.dist;
}

/// The simulator as a daemon frame source (the daemon's own `SimFrames` runs a fixed
/// script): a simulator error ends the run as a fatal source error naming it.
pub struct SimFrames(pub trax_sim::SimSource);

impl trax_tracker::source::FrameSource for SimFrames {
    type Error = traxbox::source::SourceError;

    fn next_frame(
        &mut self,
    ) -> Result<Option<trax_tracker::source::Frame<'_>>, traxbox::source::SourceError> {
        self.0
            .next_frame()
            .map_err(|e| traxbox::source::SourceError::fatal(format!("simulator: {e}")))
    }

    fn size(&self) -> (usize, usize) {
        self.0.size()
    }
}
