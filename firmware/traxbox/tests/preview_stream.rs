//! Previews over a 115200 baud pty: the daemon runs the simulator in-process, the test asks
//! for previews as the host would and records the whole stream.
//!
//! Checked: every preview decodes to exactly the downscale of the frame it came from
//! (PSNR >= 35 dB; it is lossless), Frames arrive one per camera frame in order with the same
//! content as a run without previews, no frame period carries more than the 384 bytes of a
//! 115200 baud UART once a preview packet is in it, each preview is followed by a Setup with
//! its seq (naming OutOfFocus on a scene defocused by 3 px), Off abandons a preview and Once
//! sends exactly one.
#![cfg(unix)]
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::collections::HashMap;
use std::io::Read;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use trax_sim::{SimError, SimSource};
use trax_tracker::source::{Frame, FrameSource};
use trax_wire::{
    Decoder, Msg, PreviewAssembler, PreviewError, PreviewRate, PreviewRequest, PreviewSize,
    Progress, SetupProblem,
};
use traxbox::daemon::{Daemon, Options, PreviewCounters};
use traxbox::source::sim;
use traxbox::spec::SinkSpec;

/// The budget of one frame period at 115200 baud and 30 fps (docs/wire.md 11.5).
const BUDGET: usize = 384;

/// The simulator, keeping a copy of the last frame it handed out.
struct Recording {
    sim: SimSource,
    last: Vec<u8>,
}

impl FrameSource for Recording {
    type Error = SimError;

    fn next_frame(&mut self) -> Result<Option<Frame<'_>>, SimError> {
        let f = self.sim.next_frame()?;
        if let Some(f) = &f {
            self.last.clear();
            for y in 0..f.view.height() {
                for x in 0..f.view.width() {
                    self.last.push(f.view.get(x, y));
                }
            }
        }
        Ok(f)
    }

    fn size(&self) -> (usize, usize) {
        self.sim.size()
    }
}

/// One recorded run: the packets with their sizes on the wire, and the frames previewed.
struct Run {
    packets: Vec<(Msg, usize)>,
    /// Frame seq -> the full frame, for every frame a preview was started from.
    previewed: HashMap<u32, Vec<u8>>,
    counters: PreviewCounters,
    frames: u64,
    latency_mean_us: u64,
}

/// What the host asks before a step, given the frames processed so far and the counters.
type Control<'a> = dyn FnMut(u64, &PreviewCounters) -> Vec<PreviewRequest> + 'a;

/// Runs the daemon on the default board scene (defocused by `defocus` px) through a pty, for
/// `frames` frames or until `done` says so (then 15 frames more).
fn run(
    defocus: f64,
    frames: Option<u64>,
    control: &mut Control,
    done: &dyn Fn(&PreviewCounters) -> bool,
) -> Run {
    let mut profile = board_config::Profile::default();
    let link = traxbox::sink::open(&SinkSpec::Pty, 115_200).expect("open a pty");
    let pty = link.pty_path.clone().expect("pty path");
    let mut s = sim::open(None, 30, 5).expect("simulator");
    s.scene_mut().defocus_px = defocus;
    sim::calibrate(&s, &mut profile.camera);
    let mut src = Recording {
        sim: s,
        last: Vec::new(),
    };

    let mut port = serialport::new(&pty, 115_200)
        .timeout(Duration::from_millis(100))
        .open()
        .expect("open the pty's slave side");
    let mut reader = port.try_clone().expect("clone the slave port");
    let stop = Arc::new(AtomicBool::new(false));
    let stop_reader = Arc::clone(&stop);
    let host = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let mut buf = [0u8; 4096];
        let mut quiet = 0;
        loop {
            match reader.read(&mut buf) {
                Ok(n) if n > 0 => {
                    bytes.extend_from_slice(&buf[..n]);
                    quiet = 0;
                }
                _ => {
                    if stop_reader.load(Ordering::Relaxed) {
                        quiet += 1;
                        if quiet > 5 {
                            break;
                        }
                    }
                }
            }
        }
        bytes
    });

    let mut daemon = Daemon::new(&profile, src.size(), link, Options::default()).expect("daemon");
    let mut previewed = HashMap::new();
    let mut n = 0u64;
    let mut after_done = None;
    loop {
        if frames.is_some_and(|f| n >= f) || after_done.is_some_and(|d| n >= d + 15) {
            break;
        }
        assert!(n < 2000, "the run did not finish in 2000 frames");
        let before = daemon.preview_counters();
        let requests = control(n, &before);
        for r in &requests {
            trax_wire::write_msg(&mut port, &Msg::PreviewRequest(*r)).expect("write a request");
        }
        if !requests.is_empty() {
            // Let the daemon's reader take the request before the next frame.
            std::thread::sleep(Duration::from_millis(500));
        }
        let step = daemon.step(&mut src).expect("step");
        assert_eq!(step, traxbox::daemon::Step::Frame);
        let c = daemon.preview_counters();
        if c.started > before.started {
            previewed.insert(n as u32, src.last.clone());
        }
        n += 1;
        if after_done.is_none() && done(&c) {
            after_done = Some(n);
        }
        // Keep roughly to the pty reader's pace.
        if n.is_multiple_of(8) {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let counters = daemon.preview_counters();
    let summary = daemon.finish();
    stop.store(true, Ordering::Relaxed);
    let bytes = host.join().expect("host thread");
    let mut dec = Decoder::new();
    let mut packets = Vec::new();
    let mut since = 0;
    for b in bytes {
        since += 1;
        if let Some(m) = dec.push(b) {
            packets.push((m.expect("every packet decodes"), since));
            since = 0;
        }
    }
    Run {
        packets,
        previewed,
        counters,
        frames: n,
        latency_mean_us: summary.latency_mean_us,
    }
}

/// Frame packets of a run, in order.
fn frames_of(r: &Run) -> Vec<trax_wire::Frame> {
    r.packets
        .iter()
        .filter_map(|(m, _)| match m {
            Msg::Frame(f) => Some(f.clone()),
            _ => None,
        })
        .collect()
}

/// A frame period's packets as docs/wire.md 11.5 counts them: from a Frame (with the Board
/// sent just before it) to the next; every packet counts, whatever its kind.
struct Window {
    bytes: usize,
    preview_packets: usize,
    /// Packets other than the Frame and the preview's (Board, Hello, Stats, Log).
    kept_packets: usize,
    frame_seq: Option<u32>,
}

fn windows(r: &Run) -> Vec<Window> {
    let mut out = vec![Window {
        bytes: 0,
        preview_packets: 0,
        kept_packets: 0,
        frame_seq: None,
    }];
    let mut board = 0;
    for (m, len) in &r.packets {
        if board > 0 && !matches!(m, Msg::Frame(_)) {
            out.last_mut().unwrap().bytes += board;
            board = 0;
        }
        match m {
            Msg::Board(_) => board = *len,
            Msg::Frame(f) => {
                out.push(Window {
                    bytes: board + len,
                    preview_packets: 0,
                    kept_packets: usize::from(board > 0),
                    frame_seq: Some(f.seq),
                });
                board = 0;
            }
            Msg::PreviewChunk(_) | Msg::Setup(_) => {
                let w = out.last_mut().unwrap();
                w.bytes += len;
                w.preview_packets += 1;
            }
            _ => {
                let w = out.last_mut().unwrap();
                w.bytes += len;
                w.kept_packets += 1;
            }
        }
    }
    out
}

/// A received preview and what followed it.
struct Received {
    id: u8,
    seq: u32,
    width: u16,
    height: u16,
    pixels: Vec<u8>,
    chunks: usize,
    /// Frame periods from its first chunk to its Setup, both included.
    periods: usize,
    setup: Option<trax_wire::Setup>,
}

/// Assembles every preview of the stream; also returns the losses the assembler reported.
fn previews(r: &Run) -> (Vec<Received>, Vec<PreviewError>) {
    let mut asm = PreviewAssembler::new(vec![0u8; 640 * 480]);
    let mut got: Vec<Received> = Vec::new();
    let mut lost = Vec::new();
    let mut frame_index = 0usize;
    let mut first_chunk_at = 0usize;
    let mut chunks = 0usize;
    let mut awaiting_setup = false;
    for (m, _) in &r.packets {
        match m {
            Msg::Frame(_) => frame_index += 1,
            Msg::PreviewChunk(c) => {
                assert!(
                    !awaiting_setup,
                    "a chunk came between a preview and its Setup"
                );
                if c.index == 0 {
                    first_chunk_at = frame_index;
                    chunks = 0;
                }
                chunks += 1;
                match asm.push(c) {
                    Ok(Progress::Complete(img)) => {
                        got.push(Received {
                            id: img.id,
                            seq: img.seq,
                            width: img.width,
                            height: img.height,
                            pixels: img.pixels.to_vec(),
                            chunks,
                            periods: 0,
                            setup: None,
                        });
                        awaiting_setup = true;
                    }
                    Ok(_) => {}
                    Err(e) => lost.push(e),
                }
            }
            Msg::Setup(s) => {
                let last = got.last_mut().expect("a Setup after a preview");
                assert!(awaiting_setup, "a second Setup for preview {}", last.id);
                last.setup = Some(s.clone());
                last.periods = frame_index - first_chunk_at + 1;
                awaiting_setup = false;
            }
            _ => {}
        }
    }
    if let Some(e) = asm.finish() {
        lost.push(e);
    }
    (got, lost)
}

fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let se: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum();
    let mse = se / a.len() as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// Checks a received preview against the downscale of the frame it names.
fn check_pixels(r: &Run, p: &Received) -> f64 {
    let frame = r.previewed.get(&p.seq).unwrap_or_else(|| {
        panic!(
            "preview {} names frame {}, which was not previewed",
            p.id, p.seq
        )
    });
    let size = match p.width {
        160 => PreviewSize::Quarter,
        320 => PreviewSize::Half,
        640 => PreviewSize::Full,
        w => panic!("preview width {w}"),
    };
    let mut want = vec![0u8; 640 * 480];
    let (w, h) = trax_wire::downscale(frame, 640, 480, 640, 1, size, &mut want).unwrap();
    assert_eq!((w, h), (p.width, p.height));
    let want = &want[..w as usize * h as usize];
    let db = psnr(&p.pixels, want);
    assert!(db >= 35.0, "preview {}: PSNR {db:.1} dB", p.id);
    assert_eq!(
        &p.pixels[..],
        want,
        "lossless: preview {} is the exact downscale",
        p.id
    );
    db
}

#[test]
fn previews_decode_exactly_and_frames_keep_their_pace() {
    let quarter = |rate| PreviewRequest {
        rate,
        size: PreviewSize::Quarter,
    };
    let mut off_sent = false;
    let mut control = |n: u64, c: &PreviewCounters| {
        if n == 0 {
            return vec![quarter(PreviewRate::EveryMs(0))];
        }
        // Preview 1 is 10 chunks in: Off abandons it, then one Half preview.
        if !off_sent && c.completed == 1 && c.started == 2 && c.chunks >= 120 {
            off_sent = true;
            return vec![
                quarter(PreviewRate::Off),
                PreviewRequest {
                    rate: PreviewRate::Once,
                    size: PreviewSize::Half,
                },
            ];
        }
        Vec::new()
    };
    let with = run(0.0, None, &mut control, &|c| c.completed == 2);
    let c = with.counters;
    println!("counters: {c:?}");
    assert_eq!(c.budget, BUDGET);
    assert_eq!((c.started, c.completed, c.abandoned), (3, 2, 1));

    // Frames: one per camera frame, in order.
    let frames = frames_of(&with);
    assert_eq!(frames.len() as u64, with.frames);
    for (k, f) in frames.iter().enumerate() {
        assert_eq!(f.seq, k as u32, "Frame seq contiguous");
    }

    // Budget: no period with a preview packet carries more than 384 bytes.
    let ws = windows(&with);
    let max_all = ws.iter().map(|w| w.bytes).max().unwrap();
    let max_preview = ws
        .iter()
        .filter(|w| w.preview_packets > 0)
        .map(|w| w.bytes)
        .max()
        .unwrap();
    for w in &ws {
        if w.preview_packets > 0 {
            assert!(
                w.bytes <= BUDGET,
                "period of Frame {:?}: {} bytes with {} preview packets",
                w.frame_seq,
                w.bytes,
                w.preview_packets
            );
        }
    }
    assert_eq!(
        c.max_period_bytes, max_all,
        "the daemon's count is the wire's"
    );
    // Board, Hello and Stats count in the budget too: periods that carry one of them and a
    // preview packet exist, and stay within it.
    let shared = ws
        .iter()
        .filter(|w| w.preview_packets > 0 && w.kept_packets > 0)
        .count();
    assert!(
        shared > 0,
        "no period with a preview packet and a Board, Hello or Stats"
    );

    // Previews: 0 (Quarter) and 2 (Half) complete and exact; 1 abandoned by Off.
    let (got, lost) = previews(&with);
    assert_eq!(got.iter().map(|p| p.id).collect::<Vec<_>>(), vec![0, 2]);
    assert_eq!(
        lost.iter()
            .map(|e| match e {
                PreviewError::Incomplete { id, .. } => *id,
                e => panic!("unexpected {e:?}"),
            })
            .collect::<Vec<_>>(),
        vec![1]
    );
    for p in &got {
        let db = check_pixels(&with, p);
        let setup = p.setup.as_ref().expect("a Setup after the preview");
        assert_eq!(setup.seq, p.seq);
        assert_eq!(setup.board_seen, [true; 3], "{setup:?}");
        assert!(setup.problems.is_empty(), "{:?}", setup.problems);
        println!(
            "preview {} ({}x{}) of frame {}: PSNR {db} dB, {} chunks, {} frame periods = {:.2} s at 30 fps, Setup: blur {:?} centi-px, {} tags, problems {:?}",
            p.id,
            p.width,
            p.height,
            p.seq,
            p.chunks,
            p.periods,
            p.periods as f64 / 30.0,
            setup.blur_centi_px,
            setup.tags_seen,
            setup.problems
        );
    }
    assert_eq!((got[0].width, got[0].height), (160, 120));
    assert_eq!((got[1].width, got[1].height), (320, 240));
    // Once: nothing after the Half preview's Setup.
    let last_setup = with
        .packets
        .iter()
        .rposition(|(m, _)| matches!(m, Msg::Setup(_)))
        .unwrap();
    assert!(!with.packets[last_setup..]
        .iter()
        .any(|(m, _)| matches!(m, Msg::PreviewChunk(_))));

    // The same frames without previews: Frame count, order and content identical.
    let without = run(0.0, Some(with.frames), &mut |_, _| Vec::new(), &|_| false);
    let plain = frames_of(&without);
    assert_eq!(plain.len(), frames.len());
    for (a, b) in frames.iter().zip(&plain) {
        assert_eq!(
            (a.seq, a.capture_us, &a.tags),
            (b.seq, b.capture_us, &b.tags)
        );
    }
    let max_plain = windows(&without).iter().map(|w| w.bytes).max().unwrap();
    println!(
        "{} frames; bytes per frame period max {max_all} with previews ({max_preview} in periods with a preview packet), {max_plain} without; budget {BUDGET}; capture-to-send latency mean {} us with previews, {} us without",
        with.frames, with.latency_mean_us, without.latency_mean_us
    );
}

#[test]
fn a_defocused_camera_is_named_in_the_setup_after_its_preview() {
    let mut control = |n: u64, _: &PreviewCounters| {
        if n == 0 {
            vec![PreviewRequest {
                rate: PreviewRate::Once,
                size: PreviewSize::Quarter,
            }]
        } else {
            Vec::new()
        }
    };
    let r = run(3.0, None, &mut control, &|c| c.completed == 1);
    let (got, lost) = previews(&r);
    assert!(lost.is_empty(), "{lost:?}");
    assert_eq!(got.len(), 1, "Once sends one preview");
    let p = &got[0];
    let db = check_pixels(&r, p);
    let setup = p.setup.as_ref().expect("a Setup after the preview");
    assert_eq!(setup.seq, p.seq);
    println!(
        "defocus 3 px: preview of frame {} PSNR {db} dB, {} chunks, {} periods; Setup blur {:?} centi-px, problems: {}",
        p.seq,
        p.chunks,
        p.periods,
        setup.blur_centi_px,
        setup
            .problems
            .iter()
            .map(|p| p.to_string())
            .collect::<Vec<_>>()
            .join(" | ")
    );
    assert!(
        setup
            .problems
            .iter()
            .any(|p| matches!(p, SetupProblem::OutOfFocus { .. })),
        "{:?}",
        setup.problems
    );
}
