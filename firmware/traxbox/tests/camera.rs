//! A real V4L2 camera (`camera` feature): the first capture device streams 640 x 480 GREY
//! or YUYV frames of the granted size with increasing timestamps.
//!
//! Without a usable camera the test prints `camera: SKIP: <reason>` and passes, so that a
//! machine without one can run the suite. `TRAXBOX_CAMERA_TEST=require` makes a missing or
//! unusable camera a failure that names what is missing: set it where a camera must be
//! present (a board, or a VM with vivid loaded), so that a broken capture path cannot pass
//! as a skip.
#![cfg(feature = "camera")]

use trax_tracker::source::FrameSource;
use traxbox::source::v4l::{list_cameras, CameraRequest, V4lSource};

/// Passes with a printed reason, or fails when `TRAXBOX_CAMERA_TEST=require`.
fn skip(reason: &str) {
    if std::env::var("TRAXBOX_CAMERA_TEST").as_deref() == Ok("require") {
        panic!("camera: {reason}, and TRAXBOX_CAMERA_TEST=require");
    }
    println!("camera: SKIP: {reason} (set TRAXBOX_CAMERA_TEST=require to make this a failure)");
}

#[test]
fn first_capture_device_delivers_frames_of_the_granted_size() {
    let devices = list_cameras();
    let unreadable: Vec<String> = devices
        .iter()
        .filter_map(|d| d.as_ref().err().map(|e| e.to_string()))
        .collect();
    let Some(cam) = devices.into_iter().flatten().find(|c| c.capture) else {
        let queried = if unreadable.is_empty() {
            String::new()
        } else {
            format!("; could not query {}", unreadable.join("; "))
        };
        skip(&format!(
            "no V4L2 capture device in /dev/video*{queried} (load vivid for a virtual one: \
             modprobe vivid, see shared/V4L2-VM.md)"
        ));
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
            skip(&format!(
                "{} cannot stream 640x480 GREY/YUYV: {e}",
                cam.path.display()
            ));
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
