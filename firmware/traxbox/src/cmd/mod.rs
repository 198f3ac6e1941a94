//! One module per subcommand: its arguments and its entry point.

pub mod calibrate;
pub mod detect;
pub mod doctor;
pub mod run;
pub mod sim;
pub mod tags;
