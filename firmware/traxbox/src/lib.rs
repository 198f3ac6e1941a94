//! The camera box: frame sources, the tracking loop and packet sinks behind the `traxbox` CLI.
//!
//! Data flows source -> [`daemon`] (tracker, packets, statistics) -> [`writer`] -> sink:
//!
//! - [`spec`]: the `--source` and `--sink` syntax, parsed with errors that say what to type;
//! - `calib`: camera calibration from views of the calibration sheet (Zhang, then LM; `sim`
//!   feature, for the sheet's layout);
//! - [`capture`]: camera buffers (GREY, YUYV) viewed in place as grey frames;
//! - [`source`]: every frame source behind one type, one module per kind: `source::sim`
//!   (trax-sim's `SimSource`, only with the `sim` feature), `source::dir` (PNG frames),
//!   `source::v4l` (V4L2 capture, only with the `camera` feature);
//! - [`sink`]: serial port, pty, TCP, file and stdout;
//! - [`tcp`]: the TCP sink: listening, one host at a time, the newest taking over;
//! - [`writer`]: the sending thread and its bounded, drop-oldest packet queue;
//! - [`profile`]: profile values mapped onto tracker parameters and the Hello message;
//! - [`stats`]: per-frame timings, rates and drops;
//! - [`daemon`]: the per-frame loop, allocation-free after start-up;
//! - [`log`]: a small levelled logger to stderr;
//! - [`feature`]: what this build carries (the `sim` feature) and the error for what it lacks.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod log;

pub mod calib;
pub mod capture;
pub mod daemon;
pub mod feature;
pub mod profile;
pub mod setup;
pub mod sink;
pub mod source;
pub mod spec;
pub mod stats;
pub mod tcp;
pub mod writer;
