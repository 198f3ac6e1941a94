//! One module per subcommand: its arguments and its entry point.
//!
//! Without the `sim` feature, `sim` is [`without_sim`]'s stand-in, which takes any
//! arguments and says which feature the command needs.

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
pub use without_sim::sim;
