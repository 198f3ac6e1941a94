//! The PC side of traxbox: the serial link, the table model, Train Trax and its display.
//!
//! - [`link`]: bytes from a serial port, pty, file or stdin -> checked packets; resync,
//!   staleness, reconnects, recording and replay;
//! - [`table`]: wire frames -> the tags on the board in board coordinates;
//! - [`game`]: Train Trax rules on a fixed time step, deterministic from a seed;
//! - rendering, the window and the demo player sit on top of these.

pub mod demo;
pub mod game;
pub mod link;
pub mod render;
pub mod sound;
pub mod table;
#[cfg(feature = "window")]
pub mod window;
