//! The virtual camera box: a shared simulator scene in, wire packets on a pty out, in a thread.
//!
//! It is the box's per-frame path without the hardware: trax-sim renders what the webcam
//! would see of the scene, the trax-tracker pipeline finds the tags, the table frame and
//! their planar poses, and the packets go out through a pseudo-terminal whose other end
//! the host opens with the same link code as a real cable. The traxbox daemon library
//! does not yet report planar poses or the Board message (it runs the bare detector), so
//! this loop runs the tracker pipeline itself; the packets are the same wire messages.
//!
//! Paced mode renders at the scene's frame rate in wall time (the windowed demo); stepped
//! mode renders one frame per [`VirtualBox::step`], so a headless run is deterministic and
//! as fast as the machine allows.

use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serialport::{SerialPort, TTYPort};
use trax_sim::{Scene, SimSource};
use trax_tracker::camera::CameraModel;
use trax_tracker::pipeline::{FrameReport, Pipeline};
use trax_tracker::source::FrameSource;
use trax_tracker::table::{Roles, TableFrame};
use trax_tracker::track::{TrackParams, TrackState};
use trax_tracker::{Limits, Params};
use trax_wire::{Board, CameraPose, Msg, PlanarPose, TagEntry, TagState};

/// How often Hello and Board are sent again, so a host that opens the link late gets them.
const RESEND_EVERY_FRAMES: u64 = 60;
/// Stats period in frames (about one second).
const STATS_EVERY_FRAMES: u64 = 30;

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
    /// Bytes written to the pty.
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
    pty_path: String,
    gate: Option<SyncSender<()>>,
    thread: Option<JoinHandle<()>>,
}

/// A rotation matrix (row-major) as a rotation vector in radians.
pub fn matrix_to_rotvec(r: &[[f32; 3]; 3]) -> [f32; 3] {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let cos = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0);
    let th = cos.acos();
    if th < 1e-6 {
        return [0.0; 3];
    }
    let v = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let s = th.sin();
    if s > 1e-4 {
        let k = th / (2.0 * s);
        return [v[0] * k, v[1] * k, v[2] * k];
    }
    // Near 180 degrees: the axis from the diagonal, its signs from the off-diagonal terms.
    let x = ((r[0][0] + 1.0) / 2.0).max(0.0).sqrt();
    let mut y = ((r[1][1] + 1.0) / 2.0).max(0.0).sqrt();
    let mut z = ((r[2][2] + 1.0) / 2.0).max(0.0).sqrt();
    if r[0][1] < 0.0 {
        y = -y;
    }
    if r[0][2] < 0.0 {
        z = -z;
    }
    [x * th, y * th, z * th]
}

/// The Board message for a tracker table frame.
pub fn board_message(t: &TableFrame) -> Option<Board> {
    let camera_from_board = CameraPose::from_rotvec_mm(matrix_to_rotvec(&t.r), t.t)?;
    let q = |v: f32| (v * 10.0).round() as i32;
    Some(Board {
        camera_from_board,
        corners: t.corners_mm.map(|c| [q(c[0]), q(c[1])]),
    })
}

/// The Frame message for a tracker report.
pub fn frame_message(seq: u32, report: &FrameReport, processing_us: u32) -> Msg {
    let mut tags = trax_wire::heapless::Vec::new();
    for t in report.tags() {
        let state = match t.state {
            TrackState::Seen => TagState::Seen,
            TrackState::Occluded => TagState::Occluded,
            TrackState::Lifted => TagState::Lifted,
        };
        let planar = if state == TagState::Lifted {
            None
        } else {
            t.planar
                .and_then(|p| PlanarPose::from_mm_deg(p.x_mm, p.y_mm, p.theta_deg))
        };
        // The camera pose goes out only when the Board transform and planar do not imply it.
        let camera = if planar.is_none() {
            t.pose
                .and_then(|p| CameraPose::from_rotvec_mm(matrix_to_rotvec(&p.r), p.t))
        } else {
            None
        };
        let entry = TagEntry {
            id: t.id.min(255) as u8,
            track: (t.track & 0xff) as u8,
            state,
            planar,
            camera,
            quality: (t.quality.clamp(0.0, 1.0) * 255.0).round() as u8,
        };
        if tags.push(entry).is_err() {
            break;
        }
    }
    Msg::Frame(trax_wire::Frame {
        seq,
        capture_us: report.timestamp_us,
        processing_us,
        tags,
    })
}

/// The box's Hello for a simulator camera.
pub fn hello_for(camera: &trax_sim::Camera, tag_mm: f32) -> trax_wire::Hello {
    let mut firmware = trax_wire::heapless::String::new();
    let _ = firmware.push_str(concat!("sim-", env!("CARGO_PKG_VERSION")));
    let mut family = trax_wire::heapless::String::new();
    let _ = family.push_str(trax_tracker::FAMILY);
    let mut codes = trax_wire::heapless::Vec::new();
    for &c in trax_tracker::code::CODES.iter().take(trax_wire::MAX_CODES) {
        let _ = codes.push(c);
    }
    trax_wire::Hello {
        protocol: trax_wire::PROTOCOL_VERSION,
        firmware,
        width: camera.width as u16,
        height: camera.height as u16,
        fx: camera.fx as f32,
        fy: camera.fy as f32,
        cx: camera.cx as f32,
        cy: camera.cy as f32,
        dist: camera.dist.map(|d| d as f32),
        tag_size_mm: tag_mm,
        family,
        codes,
    }
}

impl VirtualBox {
    /// Starts the box on `scene` with noise seed `seed`; the host opens [`VirtualBox::pty_path`].
    pub fn start(scene: Scene, seed: u64, pacing: Pacing) -> Result<VirtualBox, String> {
        let cam = scene.camera;
        let fps = 30.0;
        let shared_scene: SharedScene = Arc::new(Mutex::new(scene.clone()));
        let from_shared = Arc::clone(&shared_scene);
        let script: trax_sim::source::Script = Box::new(move |_k, s: &mut Scene| {
            // A poisoned lock still holds a usable scene (plain data).
            *s = from_shared
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .clone();
        });
        let mut source = SimSource::new(scene, seed)
            .and_then(|s| s.with_fps(fps))
            .map_err(|e| format!("virtual camera: {e}"))?
            .with_script(script);
        let (master, slave) = TTYPort::pair()
            .map_err(|e| format!("cannot create a pseudo-terminal for the virtual box: {e}"))?;
        let pty_path = slave
            .name()
            .ok_or("the pseudo-terminal has no name: /dev/pts missing?")?;
        let (w, h) = (cam.width, cam.height);
        let camera = CameraModel {
            fx: cam.fx as f32,
            fy: cam.fy as f32,
            cx: cam.cx as f32,
            cy: cam.cy as f32,
            dist: cam.dist.map(|d| d as f32),
        };
        let tag_mm = trax_sim::tag::SPEC_SIZE_MM as f32;
        let hello = Msg::Hello(hello_for(&cam, tag_mm));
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
        let sh = Arc::clone(&shared);
        let thread = std::thread::Builder::new()
            .name("virtual-box".into())
            .spawn(move || {
                let _keep_slave = slave;
                let mut pipeline = Pipeline::new(
                    w,
                    h,
                    Params::default(),
                    Limits::default(),
                    camera,
                    tag_mm,
                    Roles::default(),
                    TrackParams::default(),
                );
                let r = run(&sh, &mut source, &mut pipeline, master, hello, gate_rx, fps);
                if let Err(e) = r {
                    *sh.error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e);
                }
            })
            .map_err(|e| format!("cannot start the virtual box thread: {e}"))?;
        Ok(VirtualBox {
            shared,
            scene: shared_scene,
            pty_path,
            gate: gate_tx,
            thread: Some(thread),
        })
    }

    /// The pty the host opens (e.g. /dev/pts/3).
    pub fn pty_path(&self) -> &str {
        &self.pty_path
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

fn send(sh: &Shared, out: &mut TTYPort, msg: &Msg) -> Result<(), String> {
    let n =
        trax_wire::write_msg(out, msg).map_err(|e| format!("virtual box: write failed: {e}"))?;
    sh.bytes.fetch_add(n as u64, Ordering::Relaxed);
    Ok(())
}

fn run(
    sh: &Shared,
    source: &mut SimSource,
    pipeline: &mut Pipeline,
    mut out: TTYPort,
    hello: Msg,
    gate: Option<Receiver<()>>,
    fps: f64,
) -> Result<(), String> {
    send(sh, &mut out, &hello)?;
    let start = Instant::now();
    let period = Duration::from_secs_f64(1.0 / fps);
    let mut seq: u32 = 0;
    let mut board: Option<Board> = None;
    let mut window_start = Instant::now();
    let mut window_frames = 0u32;
    let mut proc_sum_us = 0u64;
    while !sh.stop.load(Ordering::Relaxed) {
        match &gate {
            Some(g) => match g.recv_timeout(Duration::from_millis(100)) {
                Ok(()) => {}
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => return Ok(()),
            },
            None => {
                let due = start + period * seq;
                let now = Instant::now();
                if due > now {
                    std::thread::sleep(due - now);
                }
            }
        }
        let t0 = Instant::now();
        let frame = source
            .next_frame()
            .map_err(|e| format!("virtual camera: {e}"))?;
        let Some(frame) = frame else { return Ok(()) };
        let report = pipeline
            .process(&frame.view, frame.timestamp_us)
            .map_err(|e| format!("tracker: {e:?}"))?;
        let processing_us = t0.elapsed().as_micros().min(u32::MAX as u128) as u32;
        if let Some(t) = report.table {
            sh.frames_with_table.fetch_add(1, Ordering::Relaxed);
            if report.table_changed || board.is_none() {
                board = board_message(&t);
                if let Some(b) = board {
                    send(sh, &mut out, &Msg::Board(b))?;
                }
            }
        }
        let msg = frame_message(seq, report, processing_us);
        send(sh, &mut out, &msg)?;
        let k = u64::from(seq) + 1;
        if k % RESEND_EVERY_FRAMES == 0 {
            send(sh, &mut out, &hello)?;
            if let Some(b) = board {
                send(sh, &mut out, &Msg::Board(b))?;
            }
        }
        window_frames += 1;
        proc_sum_us += u64::from(processing_us);
        if k % STATS_EVERY_FRAMES == 0 {
            let secs = window_start.elapsed().as_secs_f64().max(1e-6);
            let mean = (proc_sum_us / u64::from(window_frames.max(1))) as u32;
            let stats = trax_wire::Stats {
                fps_centi: ((f64::from(window_frames) / secs) * 100.0).min(65535.0) as u16,
                frames_dropped: 0,
                link_errors: 0,
                processing_us: mean,
                // Capture to send is the processing time here: the frame is written at once.
                latency_us: mean,
            };
            send(sh, &mut out, &Msg::Stats(stats))?;
            window_start = Instant::now();
            window_frames = 0;
            proc_sum_us = 0;
        }
        let _ = out.flush();
        seq = seq.wrapping_add(1);
        sh.frames.fetch_add(1, Ordering::Relaxed);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotvec_round_trips_through_the_matrix() {
        for rv in [
            [0.1f32, -0.2, 0.3],
            [0.0, 0.0, 3.0],
            [2.9, 0.3, -0.2],
            [0.0, 0.0, 0.0],
        ] {
            let m = crate::table::rotvec_to_matrix(rv);
            let back = matrix_to_rotvec(&m);
            for i in 0..3 {
                assert!((back[i] - rv[i]).abs() < 2e-3, "{rv:?} -> {back:?}");
            }
        }
    }
}
