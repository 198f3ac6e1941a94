//! Opens a real V4L2 camera when the machine has one (`camera` feature); skipped otherwise.
#![cfg(feature = "camera")]

use trax_tracker::source::FrameSource;
use traxbox::source::v4l::{list_cameras, CameraRequest, V4lSource};

#[test]
fn first_capture_device_delivers_frames_of_the_granted_size() {
    let Some(cam) = list_cameras().into_iter().flatten().find(|c| c.capture) else {
        eprintln!(
            "SKIPPED: no V4L2 capture device in /dev/video* (see shared/V4L2-VM.md for vivid)"
        );
        return;
    };
    let req = CameraRequest {
        path: cam.path.clone(),
        size: (640, 480),
        fps: 30,
        formats: vec![
            board_config::PixelFormat::Grey,
            board_config::PixelFormat::Yuyv,
        ],
        controls: Default::default(),
    };
    let mut src = match V4lSource::open(req) {
        Ok(s) => s,
        Err(e) => {
            eprintln!(
                "SKIPPED: {} cannot stream 640x480 GREY/YUYV: {}",
                cam.path.display(),
                e
            );
            return;
        }
    };
    let g = src.granted();
    assert_eq!((g.layout.width, g.layout.height), (640, 480));
    let mut last = None;
    for _ in 0..5 {
        let f = src.next_frame().unwrap().unwrap();
        assert_eq!((f.view.width(), f.view.height()), (640, 480));
        assert_eq!(f.view.step(), g.layout.format.bytes_per_pixel());
        if let Some(t) = last {
            assert!(f.timestamp_us > t, "timestamps must increase");
        }
        last = Some(f.timestamp_us);
    }
}
