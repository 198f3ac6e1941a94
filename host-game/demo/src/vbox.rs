//! The virtual camera box: a shared simulator scene in, wire packets on loopback TCP out, in
//! a thread.
//!
//! It is the real box's daemon (traxbox's [`Daemon`]: tracker pipeline, wire packets, the
//! bounded writer, Hello/Board/Stats) with the simulator as its camera: trax-sim renders what
//! the webcam would see of the scene, and the packets go out through the daemon's TCP sink on
//! `127.0.0.1` (a port the system picks), which the host connects to with the same link code
//! as a box on the network ([`VirtualBox::endpoint`]). Loopback TCP exists on every system
//! the host runs on (Linux, macOS, Windows), where a pty does not. Previews are paced as on
//! a pty (the slowest supported link, [`traxbox::daemon::PTY_BUDGET_BAUD`]).
//!
//! Paced mode renders at the scene's frame rate in wall time (the windowed demo); stepped
//! mode renders one frame per [`VirtualBox::step`], so a headless run is deterministic and
//! as fast as the machine allows.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use host_game::link::Endpoint;
use trax_sim::{Scene, SimSource};
use trax_tracker::source::{Frame, FrameSource};
use traxbox::daemon::{Daemon, Options, Step, PTY_BUDGET_BAUD};
use traxbox::source::SourceError;

/// The shared scene: the demo player changes it between frames.
pub type SharedScene = Arc<Mutex<Scene>>;

/// How the box paces its frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pacing {
    /// At the simulator's frame rate in wall time.
    Paced,
    /// One frame per [`VirtualBox::step`].
    Stepped,
}

/// What the box thread did so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BoxCounters {
    /// Frames rendered and tracked.
    pub frames: u64,
    /// Frames whose tracker report had a table frame.
    pub frames_with_table: u64,
    /// Bytes written to the link.
    pub bytes: u64,
}

struct Shared {
    stop: AtomicBool,
    frames: AtomicU64,
    frames_with_table: AtomicU64,
    bytes: AtomicU64,
    error: Mutex<Option<String>>,
}

/// A running virtual box; dropping it stops the thread.
pub struct VirtualBox {
    shared: Arc<Shared>,
    scene: SharedScene,
    addr: std::net::SocketAddr,
    gate: Option<SyncSender<()>>,
    thread: Option<JoinHandle<()>>,
}

/// The simulator as the daemon's camera: copies the shared scene before each frame, and
/// paces itself (wall clock) or waits for the demo's step; stepped, it renders nothing
/// before the host's connection is taken, so that no stepped frame goes unheard.
struct SceneCamera {
    sim: SimSource,
    scene: SharedScene,
    gate: Option<Receiver<()>>,
    shared: Arc<Shared>,
    start: Instant,
    hosts: traxbox::tcp::Watch,
}

impl FrameSource for SceneCamera {
    type Error = SourceError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SourceError> {
        loop {
            if self.shared.stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            match &self.gate {
                Some(g) => match g.recv_timeout(Duration::from_millis(100)) {
                    Ok(()) => {
                        // The host has connected (it steps only then), but the listening
                        // thread may not have taken the connection yet.
                        while self.hosts.accepted() == 0 {
                            if self.shared.stop.load(Ordering::Relaxed) {
                                return Ok(None);
                            }
                            std::thread::sleep(Duration::from_millis(2));
                        }
                        break;
                    }
                    Err(RecvTimeoutError::Timeout) => continue,
                    Err(RecvTimeoutError::Disconnected) => return Ok(None),
                },
                None => {
                    let due =
                        Duration::from_secs_f64(self.sim.next_index() as f64 / self.sim.fps());
                    if let Some(wait) = due.checked_sub(self.start.elapsed()) {
                        std::thread::sleep(wait);
                    }
                    break;
                }
            }
        }
        // A poisoned lock still holds a usable scene (plain data).
        let scene = self.scene.lock().unwrap_or_else(|p| p.into_inner()).clone();
        *self.sim.scene_mut() = scene;
        self.sim
            .next_frame()
            .map_err(|e| SourceError::fatal(format!("virtual camera: {e}")))
    }

    fn size(&self) -> (usize, usize) {
        self.sim.size()
    }
}

/// The box's profile for a simulator camera: `base` (its roles, tracker and link sections)
/// with the simulator's exact lens and the simulator's printed tag size, since that is what
/// the virtual camera sees whatever the profile says.
fn profile_for(camera: &trax_sim::Camera, base: &board_config::Profile) -> board_config::Profile {
    let mut p = base.clone();
    p.camera.width = camera.width as u32;
    p.camera.height = camera.height as u32;
    p.camera.intrinsics = Some(board_config::Intrinsics {
        fx: camera.fx,
        fy: camera.fy,
        cx: camera.cx,
        cy: camera.cy,
    });
    p.camera.distortion = camera.dist;
    p.tags.tag_mm = trax_sim::tag::SPEC_SIZE_MM;
    p
}

/// The box's Hello for a simulator camera (what the daemon sends with the default profile
/// and `tag_mm` tags).
pub fn hello_for(camera: &trax_sim::Camera, tag_mm: f32) -> trax_wire::Hello {
    let mut profile = profile_for(camera, &board_config::Profile::default());
    profile.tags.tag_mm = tag_mm as f64;
    traxbox::profile::hello(&profile, camera.width, camera.height)
}

/// The daemon's options for the virtual box: previews paced as on a pty (the in-process
/// link has no baud rate; the host behind a real one may be a 115200-baud UART).
fn options() -> Options {
    Options {
        link_baud: Some(PTY_BUDGET_BAUD),
        ..Options::default()
    }
}

impl VirtualBox {
    /// Starts the box on `scene` with noise seed `seed` and the default profile; the host
    /// connects to [`VirtualBox::endpoint`].
    pub fn start(scene: Scene, seed: u64, pacing: Pacing) -> Result<VirtualBox, String> {
        Self::start_with(scene, seed, pacing, &board_config::Profile::default())
    }

    /// As [`VirtualBox::start`], with the box running `profile` (the same file the host
    /// reads): its tag roles, tracker parameters and link; the camera section and the tag
    /// size are the simulator's.
    pub fn start_with(
        scene: Scene,
        seed: u64,
        pacing: Pacing,
        profile: &board_config::Profile,
    ) -> Result<VirtualBox, String> {
        let profile = profile_for(&scene.camera, profile);
        let shared_scene: SharedScene = Arc::new(Mutex::new(scene.clone()));
        let sim = SimSource::new(scene, seed)
            .and_then(|s| s.with_fps(30.0))
            .map_err(|e| format!("virtual camera: {e}"))?;
        let loopback = board_config::TcpAddr {
            host: "127.0.0.1".into(),
            port: 0,
        };
        let link = traxbox::sink::open(&traxbox::spec::SinkSpec::Tcp(loopback), profile.link.baud)
            .map_err(|e| format!("virtual box: {e}"))?;
        let server = link
            .tcp
            .as_ref()
            .ok_or("virtual box: the TCP sink has no listening socket")?;
        let addr = server.local_addr();
        let hosts = server.watch();
        let shared = Arc::new(Shared {
            stop: AtomicBool::new(false),
            frames: AtomicU64::new(0),
            frames_with_table: AtomicU64::new(0),
            bytes: AtomicU64::new(0),
            error: Mutex::new(None),
        });
        let (gate_tx, gate_rx) = match pacing {
            Pacing::Stepped => {
                let (tx, rx) = sync_channel::<()>(4);
                (Some(tx), Some(rx))
            }
            Pacing::Paced => (None, None),
        };
        let mut camera = SceneCamera {
            sim,
            scene: Arc::clone(&shared_scene),
            gate: gate_rx,
            shared: Arc::clone(&shared),
            start: Instant::now(),
            hosts,
        };
        let size = camera.size();
        let sh = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("virtual-box".into())
            .spawn(move || {
                let result = Daemon::new(&profile, size, link, options()).and_then(|mut daemon| {
                    loop {
                        match daemon.step(&mut camera) {
                            Ok(Step::End) => break,
                            Ok(_) => {}
                            Err(e) => return Err(e),
                        }
                        let (frames, with_table) = daemon.frames();
                        sh.frames.store(frames, Ordering::Relaxed);
                        sh.frames_with_table.store(with_table, Ordering::Relaxed);
                        sh.bytes.store(daemon.bytes_written(), Ordering::Relaxed);
                    }
                    daemon.finish();
                    Ok(())
                });
                if let Err(e) = result {
                    *sh.error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.to_string());
                }
            })
            .map_err(|e| format!("cannot start the virtual box thread: {e}"))?;
        Ok(VirtualBox {
            shared,
            scene: shared_scene,
            addr,
            gate: gate_tx,
            thread: Some(thread),
        })
    }

    /// The loopback address the box listens on (`127.0.0.1` and the port the system gave).
    pub fn addr(&self) -> std::net::SocketAddr {
        self.addr
    }

    /// Where the host's link connects (`tcp:127.0.0.1:PORT`, [`VirtualBox::addr`]); one host
    /// at a time, a new connection takes over as on a real box's TCP sink.
    pub fn endpoint(&self) -> Endpoint {
        Endpoint::Tcp {
            host: self.addr.ip().to_string(),
            port: self.addr.port(),
        }
    }

    /// The scene the box renders; change it between frames.
    pub fn scene(&self) -> SharedScene {
        Arc::clone(&self.scene)
    }

    /// In stepped mode, lets one frame through; false once the box has stopped.
    pub fn step(&self) -> bool {
        match &self.gate {
            Some(g) => g.send(()).is_ok(),
            None => !self.shared.stop.load(Ordering::Relaxed),
        }
    }

    /// What the box did so far.
    pub fn counters(&self) -> BoxCounters {
        BoxCounters {
            frames: self.shared.frames.load(Ordering::Relaxed),
            frames_with_table: self.shared.frames_with_table.load(Ordering::Relaxed),
            bytes: self.shared.bytes.load(Ordering::Relaxed),
        }
    }

    /// Why the box stopped, if it failed.
    pub fn error(&self) -> Option<String> {
        self.shared
            .error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }
}

impl Drop for VirtualBox {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        self.gate = None;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rotvec_round_trips_through_the_matrix() {
        for rv in [
            [0.1f32, -0.2, 0.3],
            [0.0, 0.0, 3.0],
            [2.9, 0.3, -0.2],
            [0.0, 0.0, 0.0],
        ] {
            let m = trax_model::rotation::matrix_from_rotvec(rv);
            let back = trax_model::rotation::rotvec_from_matrix(&m);
            for i in 0..3 {
                assert!((back[i] - rv[i]).abs() < 2e-3, "{rv:?} -> {back:?}");
            }
        }
    }
}
