//! Black-box games: a table per game, a scripted player, the real box and game, and a judge.
//!
//! - [`table`]: the game set on a table, with light, lens and camera drawn per game;
//! - [`script`]: the scripted player and the faults it makes, on purpose or by chance;
//! - [`judge`]: the ending classified against the truth (player, program, grey);
//! - [`watch`]: what the box got wrong, frame by frame, and the faults the controls inject;
//! - [`run`]: one game (or a soak of many) through the virtual box, its loopback TCP link and the game.

pub mod judge;
pub mod run;
pub mod script;
pub mod table;
pub mod watch;

pub use judge::{Class, Verdict};
pub use run::{run_game, soak, GameOutcome, RunOptions, SoakMinute, SoakReport};
pub use script::{Deliberate, Faults, Player};
pub use table::{GameSpec, SeedSet};
pub use watch::{BoxFault, InjectedFault, Injection};
