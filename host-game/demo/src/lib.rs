//! Train Trax without hardware: the virtual camera box and the demo player.
//!
//! - [`vbox`]: simulator (trax-sim's `SimSource`) + tracker + the box's daemon in a thread,
//!   speaking the wire protocol on loopback TCP, as the real box does on its cable or Wi-Fi;
//! - [`player`]: the scripted player that moves virtual tags in the simulator's scene;
//! - [`driver`]: both of them as a source of host-game's frame loop ([`host_game::app`]).
//!
//! This crate holds everything of the board the demo needs, so that host-game's library
//! links no board code.

pub mod driver;
pub mod player;
pub mod vbox;
