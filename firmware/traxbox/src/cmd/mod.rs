//! One module per subcommand: its arguments and its entry point.
//!
//! Without the `sim` feature, `sim` and `calibrate` are [`without_sim`]'s stand-ins, which
//! take any arguments and say which feature the command needs.

#[cfg(feature = "sim")]
pub mod calibrate;
pub mod detect;
pub mod doctor;
pub mod run;
#[cfg(feature = "sim")]
pub mod sim;
pub mod tags;
#[cfg(not(feature = "sim"))]
pub mod without_sim;

#[cfg(not(feature = "sim"))]
pub use without_sim::{calibrate, sim};
