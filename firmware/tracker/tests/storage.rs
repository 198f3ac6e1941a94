//! Caller-owned storage: a detector and a pipeline working in a static block of memory,
//! sized at compile time as a no_std board would size it, give exactly the results of the
//! boxed ones; a short buffer or an unusable frame size is refused with the buffer and the
//! sizes named; a new tile size at run time needs no new memory.

use std::sync::Mutex;
use trax_sim::{Renderer, Scenario, Scene};
use trax_tracker::contour::{Border, ContourStorage, Trace};
use trax_tracker::detector::DetectorStorage;
use trax_tracker::pipeline::{DetectionReport, PipelineStorage, TagReport};
use trax_tracker::quad::QuadStorage;
use trax_tracker::rescue::WindowStorage;
use trax_tracker::storage::{Buf, BufferId, List, Sizes, StorageError};
use trax_tracker::table::TagGeometry;
use trax_tracker::threshold::ThresholdStorage;
use trax_tracker::track::{Observation, Track, TrackReport, TrackerStorage};
use trax_tracker::{Detection, Detector, GrayView, Limits, Params, Pipeline, Roles, TrackParams};

const W: usize = 640;
const H: usize = 480;
/// `Limits::default()` and `TrackParams::default().max_tracks`, written out for `const`.
const S: Sizes = Sizes {
    width: W,
    height: H,
    max_tags: 32,
    max_contour_points: 1 << 18,
    max_contours: 8192,
    max_tracks: 64,
};
/// The second-chance window's sizes.
const WS: Sizes = S.window();

/// Every buffer of a 640x480 pipeline with the default limits, as a board keeps it.
struct Memory {
    binary: [u64; S.len(BufferId::Binary)],
    tile_min: [u8; S.len(BufferId::TileMin)],
    tile_max: [u8; S.len(BufferId::TileMax)],
    spread_min: [u8; S.len(BufferId::SpreadMin)],
    spread_max: [u8; S.len(BufferId::SpreadMax)],
    tile_threshold: [u16; S.len(BufferId::TileThreshold)],
    tile_flat: [bool; S.len(BufferId::TileFlat)],
    column_min: [u8; S.len(BufferId::ColumnMin)],
    column_max: [u8; S.len(BufferId::ColumnMax)],
    previous_row: [u32; S.len(BufferId::PreviousRow)],
    smooth: [u8; S.len(BufferId::Smooth)],
    smooth_twice: [u8; S.len(BufferId::SmoothTwice)],
    smooth_ring: [u16; S.len(BufferId::SmoothRing)],
    labels: [i32; S.len(BufferId::Labels)],
    dirty: [u32; S.len(BufferId::Dirty)],
    traces: heapless::Vec<Trace, { S.len(BufferId::Traces) }>,
    borders: heapless::Vec<Border, { S.len(BufferId::Borders) }>,
    points: [[u16; 2]; S.len(BufferId::ContourPoints)],
    row_min: [u16; S.len(BufferId::RowMin)],
    row_max: [u16; S.len(BufferId::RowMax)],
    hull: [[f32; 2]; S.len(BufferId::Hull)],
    detections: heapless::Vec<Detection, { S.len(BufferId::Detections) }>,
    tracks: heapless::Vec<Track, { S.len(BufferId::Tracks) }>,
    reports: heapless::Vec<TrackReport, { S.len(BufferId::TrackReports) }>,
    assignment: heapless::Vec<Option<usize>, { S.len(BufferId::Assignment) }>,
    geometry: heapless::Vec<TagGeometry, { S.len(BufferId::Geometry) }>,
    observations: heapless::Vec<Observation, { S.len(BufferId::Observations) }>,
    tags: heapless::Vec<TagReport, { S.len(BufferId::TagReports) }>,
    detection_reports: heapless::Vec<DetectionReport, { S.len(BufferId::DetectionReports) }>,
    window_binary: [u64; WS.len(BufferId::Binary)],
    window_labels: [i32; WS.len(BufferId::Labels)],
    window_dirty: [u32; WS.len(BufferId::Dirty)],
    window_traces: heapless::Vec<Trace, { WS.len(BufferId::Traces) }>,
    window_borders: heapless::Vec<Border, { WS.len(BufferId::Borders) }>,
    window_points: [[u16; 2]; WS.len(BufferId::ContourPoints)],
}

impl Memory {
    /// Arbitrary contents: the stages must not depend on what the memory held before.
    const fn new() -> Memory {
        Memory {
            binary: [u64::MAX; S.len(BufferId::Binary)],
            tile_min: [7; S.len(BufferId::TileMin)],
            tile_max: [7; S.len(BufferId::TileMax)],
            spread_min: [7; S.len(BufferId::SpreadMin)],
            spread_max: [7; S.len(BufferId::SpreadMax)],
            tile_threshold: [7; S.len(BufferId::TileThreshold)],
            tile_flat: [true; S.len(BufferId::TileFlat)],
            column_min: [7; S.len(BufferId::ColumnMin)],
            column_max: [7; S.len(BufferId::ColumnMax)],
            previous_row: [7; S.len(BufferId::PreviousRow)],
            smooth: [7; S.len(BufferId::Smooth)],
            smooth_twice: [7; S.len(BufferId::SmoothTwice)],
            smooth_ring: [7; S.len(BufferId::SmoothRing)],
            labels: [7; S.len(BufferId::Labels)],
            dirty: [7; S.len(BufferId::Dirty)],
            traces: heapless::Vec::new(),
            borders: heapless::Vec::new(),
            points: [[7; 2]; S.len(BufferId::ContourPoints)],
            row_min: [7; S.len(BufferId::RowMin)],
            row_max: [7; S.len(BufferId::RowMax)],
            hull: [[7.0; 2]; S.len(BufferId::Hull)],
            detections: heapless::Vec::new(),
            tracks: heapless::Vec::new(),
            reports: heapless::Vec::new(),
            assignment: heapless::Vec::new(),
            geometry: heapless::Vec::new(),
            observations: heapless::Vec::new(),
            tags: heapless::Vec::new(),
            detection_reports: heapless::Vec::new(),
            window_binary: [u64::MAX; WS.len(BufferId::Binary)],
            window_labels: [7; WS.len(BufferId::Labels)],
            window_dirty: [7; WS.len(BufferId::Dirty)],
            window_traces: heapless::Vec::new(),
            window_borders: heapless::Vec::new(),
            window_points: [[7; 2]; WS.len(BufferId::ContourPoints)],
        }
    }

    fn storage(&mut self) -> PipelineStorage<'_> {
        PipelineStorage {
            detector: DetectorStorage {
                binary: Buf::from(&mut self.binary),
                threshold: ThresholdStorage {
                    tile_min: Buf::from(&mut self.tile_min),
                    tile_max: Buf::from(&mut self.tile_max),
                    spread_min: Buf::from(&mut self.spread_min),
                    spread_max: Buf::from(&mut self.spread_max),
                    tile_threshold: Buf::from(&mut self.tile_threshold),
                    tile_flat: Buf::from(&mut self.tile_flat),
                    column_min: Buf::from(&mut self.column_min),
                    column_max: Buf::from(&mut self.column_max),
                    previous_row: Buf::from(&mut self.previous_row),
                    smooth: Buf::from(&mut self.smooth),
                    smooth_twice: Buf::from(&mut self.smooth_twice),
                    smooth_ring: Buf::from(&mut self.smooth_ring),
                },
                contours: ContourStorage {
                    labels: Buf::from(&mut self.labels),
                    dirty: Buf::from(&mut self.dirty),
                    traces: List::from(&mut self.traces),
                    borders: List::from(&mut self.borders),
                    points: Buf::from(&mut self.points),
                },
                quad: QuadStorage {
                    row_min: Buf::from(&mut self.row_min),
                    row_max: Buf::from(&mut self.row_max),
                    hull: Buf::from(&mut self.hull),
                },
                detections: List::from(&mut self.detections),
                window: WindowStorage {
                    binary: Buf::from(&mut self.window_binary),
                    contours: ContourStorage {
                        labels: Buf::from(&mut self.window_labels),
                        dirty: Buf::from(&mut self.window_dirty),
                        traces: List::from(&mut self.window_traces),
                        borders: List::from(&mut self.window_borders),
                        points: Buf::from(&mut self.window_points),
                    },
                },
            },
            tracker: TrackerStorage {
                tracks: List::from(&mut self.tracks),
                reports: List::from(&mut self.reports),
                assignment: List::from(&mut self.assignment),
            },
            geometry: List::from(&mut self.geometry),
            observations: List::from(&mut self.observations),
            tags: List::from(&mut self.tags),
            detection_reports: List::from(&mut self.detection_reports),
        }
    }
}

/// One block for the whole test binary, as a board's `static`; tests take turns.
static MEMORY: Mutex<Memory> = Mutex::new(Memory::new());

/// The 16-tag frame of `benches/detect.rs` (indirect light, seed 7).
fn bench_frame() -> Vec<u8> {
    let mut r = Renderer::new(W, H).expect("renderer");
    let scene = Scene::random(7, Scenario::Indirect, 16, W, H).expect("scene");
    r.render(&scene, 7).expect("render");
    r.pixels().to_vec()
}

#[test]
fn the_const_sizes_are_the_default_ones_and_a_detector_takes_5_94_mb() {
    let limits = Limits::default();
    assert_eq!(S, Sizes::pipeline(W, H, &limits, &TrackParams::default()));
    let d = Sizes::detector(W, H, &limits);
    assert_eq!(d.len(BufferId::Labels), 307_200);
    assert_eq!(d.len(BufferId::Traces), 76_800);
    assert_eq!(d.len(BufferId::TileMin), 160 * 120);
    assert_eq!(d.len(BufferId::Binary), 10 * 480);
    assert_eq!(d.len(BufferId::Tracks), 0);
    assert_eq!(d.bytes(BufferId::Labels), 1_228_800);
    // 128 bytes more since each of the 32 detections says how much of its outline was
    // measured (`hidden_corners`, `outline_seen`: 44 -> 48 bytes a detection).
    assert_eq!(d.bytes(BufferId::Detections), 32 * 48);
    assert_eq!(d.total_bytes(), 5_941_920);
    // Of which the second-chance window (160 x 160 pixels, its own contours) takes 0.37 MB.
    assert_eq!(d.window().width, 160);
    // The tracker's share (64 tracks with their averaging windows, the frame report) is
    // about 120 kB on top; item sizes there differ between 32- and 64-bit targets.
    assert!(
        (100_000..200_000).contains(&(S.total_bytes() - d.total_bytes())),
        "{}",
        S.total_bytes()
    );
}

#[test]
fn a_detector_in_static_memory_finds_what_the_boxed_one_finds() {
    let pixels = bench_frame();
    let view = GrayView::grey(&pixels, W, H).expect("view");
    let mut boxed = Detector::boxed(W, H, Params::default(), Limits::default()).expect("boxed");
    let want = boxed.detect(&view).expect("detect").to_vec();
    assert_eq!(want.len(), 16, "{want:?}");

    let mut mem = MEMORY.lock().unwrap_or_else(|e| e.into_inner());
    let storage = mem.storage().detector;
    let mut det =
        Detector::new(W, H, Params::default(), Limits::default(), storage).expect("storage");
    for frame in 0..2 {
        let got = det.detect(&view).expect("detect").to_vec();
        assert_eq!(got, want, "frame {frame}");
        assert_eq!(det.stats().contours, boxed.stats().contours);
    }
}

#[test]
fn a_pipeline_in_static_memory_reports_what_the_boxed_one_reports() {
    let scene = Scene::board_default(Scenario::Indirect);
    let mut r = Renderer::new(W, H).expect("renderer");
    let camera = scene.camera.model();
    let (params, limits, tracks) = (Params::default(), Limits::default(), TrackParams::default());
    let roles = Roles::default();
    let mut boxed = Pipeline::boxed(&trax_tracker::PipelineConfig {
        width: W,
        height: H,
        params,
        limits,
        camera,
        tag_mm: 50.0,
        roles,
        track: tracks,
    })
    .expect("boxed pipeline");
    let mut mem = MEMORY.lock().unwrap_or_else(|e| e.into_inner());
    let storage = mem.storage();
    let mut borrowed = Pipeline::new(
        &trax_tracker::PipelineConfig {
            width: W,
            height: H,
            params,
            limits,
            camera,
            tag_mm: 50.0,
            roles,
            track: tracks,
        },
        storage,
    )
    .expect("pipeline in static memory");
    let mut tracked = 0;
    for k in 0..4u64 {
        r.render(&scene, 40 + k).expect("render");
        let view = GrayView::grey(r.pixels(), W, H).expect("view");
        let a = boxed.process(&view, k * 33_333).expect("frame");
        let (a_tags, a_dets, a_table) = (a.tags().to_vec(), a.detections().to_vec(), a.table);
        let b = borrowed.process(&view, k * 33_333).expect("frame");
        assert_eq!(b.tags(), &a_tags[..], "frame {k}");
        assert_eq!(b.detections(), &a_dets[..], "frame {k}");
        assert_eq!(b.table, a_table, "frame {k}");
        tracked = a_tags.len();
    }
    // The default board scene: 3 board tags, the start tag and 12 track tags, all tracked.
    assert_eq!((tracked, scene.tags.len()), (16, 16));
}

#[test]
fn a_short_buffer_is_named_with_the_length_it_needs() {
    let sizes = Sizes::detector(W, H, &Limits::default());
    let mut small = [0i32; 100];
    let mut storage = DetectorStorage::boxed(&sizes).expect("boxed");
    storage.contours.labels = Buf::from(&mut small);
    let err = Detector::new(W, H, Params::default(), Limits::default(), storage)
        .err()
        .expect("a short buffer must be refused");
    assert_eq!(
        err,
        StorageError::TooSmall {
            buffer: BufferId::Labels,
            needed: 307_200,
            got: 100,
            bytes: 1_228_800,
        }
    );
    let text = err.to_string();
    assert!(text.contains("`contours.labels` holds 100 items but needs 307200 (1228800 bytes)"));
    assert!(text.contains("Sizes::len(BufferId::Labels)"), "{text}");

    let mut few: heapless::Vec<Detection, 8> = heapless::Vec::new();
    let mut storage = DetectorStorage::boxed(&sizes).expect("boxed");
    storage.detections = List::from(&mut few);
    let err = Detector::new(W, H, Params::default(), Limits::default(), storage).err();
    assert_eq!(
        err,
        Some(StorageError::TooSmall {
            buffer: BufferId::Detections,
            needed: 32,
            got: 8,
            bytes: 32 * BufferId::Detections.item_bytes(),
        })
    );
}

#[test]
fn an_unusable_frame_size_is_refused_before_any_allocation() {
    for (w, h) in [(0, 480), (640, 0), (8193, 480), (640, 1 << 40)] {
        let err = Detector::boxed(w, h, Params::default(), Limits::default()).err();
        assert_eq!(
            err,
            Some(StorageError::FrameSize {
                width: w,
                height: h
            })
        );
    }
    let text = StorageError::FrameSize {
        width: 0,
        height: 480,
    }
    .to_string();
    assert_eq!(
        text,
        "frame size 0x480 is not usable: each side must be 1..=8192 pixels"
    );
    // Limits no heap can give are an error too, not an abort.
    let huge = Limits {
        max_contour_points: usize::MAX / 8,
        ..Limits::default()
    };
    let err = Detector::boxed(W, H, Params::default(), huge).err();
    assert_eq!(
        err,
        Some(StorageError::OutOfMemory {
            buffer: BufferId::ContourPoints,
            needed: usize::MAX / 8,
            bytes: (usize::MAX / 8).saturating_mul(BufferId::ContourPoints.item_bytes()),
        })
    );
}

#[test]
fn a_new_tile_size_reuses_the_storage_and_matches_a_fresh_detector() {
    let pixels = bench_frame();
    let view = GrayView::grey(&pixels, W, H).expect("view");
    let mut det = Detector::boxed(W, H, Params::default(), Limits::default()).expect("boxed");
    det.detect(&view).expect("detect");
    for tile in [4u16, 16, 64, 8] {
        let params = Params {
            tile_size: tile,
            ..Params::default()
        };
        det.set_params(params).unwrap();
        let got = det.detect(&view).expect("detect").to_vec();
        let mut fresh = Detector::boxed(W, H, params, Limits::default()).expect("boxed");
        let want = fresh.detect(&view).expect("detect").to_vec();
        assert_eq!(got, want, "tile {tile}");
        assert_eq!(det.stats(), fresh.stats(), "tile {tile}");
        if tile == 8 {
            assert_eq!(got.len(), 16);
        }
    }
}
