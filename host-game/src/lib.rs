//! The PC side of traxbox: the serial link, the table model, Train Trax and its display.
//!
//! - [`link`]: bytes from a serial port, pty, file or stdin -> checked packets; resync,
//!   staleness, reconnects, recording and replay;
//! - [`table`]: wire frames -> the tags on the board in board coordinates;
//! - [`game`]: Train Trax rules on a fixed time step, deterministic from a seed;
//! - [`preview`]: camera preview chunks -> the latest preview and set-up report;
//! - [`session`]: link messages -> game ticks and the record of the games played;
//! - [`app`]: the frame loop (window or headless, paced or stepped) shared by `trax-game`
//!   and the demo (crate `trax-demo`, which brings the virtual box);
//! - rendering, sound and the window sit on top of these.
//!
//! The library links no board code: only the wire crate and board-config are shared with
//! the box.

pub mod app;
pub mod game;
pub mod link;
pub mod preview;
pub mod render;
pub mod session;
pub mod sound;
pub mod table;
#[cfg(feature = "window")]
pub mod window;
