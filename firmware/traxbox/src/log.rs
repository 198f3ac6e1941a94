//! A levelled logger to stderr: one global level, one line per message.
//!
//! Kept tiny on purpose: the daemon logs a handful of lines at start-up and on trouble, never
//! per frame, so a logging framework would only add dependencies.

use std::sync::atomic::{AtomicU8, Ordering};

/// How important a message is; messages below the configured level are not printed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    /// Something failed and the daemon cannot carry on as configured.
    Error = 1,
    /// Something is wrong but the daemon carries on (dropped frames, camera gone).
    Warn = 2,
    /// Start-up facts: what was opened and granted.
    Info = 3,
    /// Details for finding a problem.
    Debug = 4,
}

impl Level {
    /// Parses `error`, `warn`, `info` or `debug` (any case).
    pub fn parse(s: &str) -> Result<Level, UnknownLevel> {
        match s.to_ascii_lowercase().as_str() {
            "error" => Ok(Level::Error),
            "warn" | "warning" => Ok(Level::Warn),
            "info" => Ok(Level::Info),
            "debug" | "trace" => Ok(Level::Debug),
            _ => Err(UnknownLevel(s.to_string())),
        }
    }

    /// Lower-case name as printed in each line.
    pub fn name(self) -> &'static str {
        match self {
            Level::Error => "error",
            Level::Warn => "warn",
            Level::Info => "info",
            Level::Debug => "debug",
        }
    }
}

/// A `--log-level` that is none of the four names.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("log level {0:?} is unknown: use error, warn, info or debug")]
pub struct UnknownLevel(pub String);

static LEVEL: AtomicU8 = AtomicU8::new(Level::Info as u8);

/// Sets the most detailed level that is printed.
pub fn set_level(level: Level) {
    LEVEL.store(level as u8, Ordering::Relaxed);
}

/// Whether messages at `level` are printed.
pub fn enabled(level: Level) -> bool {
    level as u8 <= LEVEL.load(Ordering::Relaxed)
}

/// Prints one line `traxbox: LEVEL: message` to stderr when `level` is enabled.
pub fn write(level: Level, args: std::fmt::Arguments<'_>) {
    if enabled(level) {
        eprintln!("traxbox: {}: {}", level.name(), args);
    }
}

/// Logs at error level: `error!("camera {} gone", path)`.
#[macro_export]
macro_rules! error { ($($t:tt)*) => { $crate::log::write($crate::log::Level::Error, format_args!($($t)*)) } }
/// Logs at warn level.
#[macro_export]
macro_rules! warn { ($($t:tt)*) => { $crate::log::write($crate::log::Level::Warn, format_args!($($t)*)) } }
/// Logs at info level.
#[macro_export]
macro_rules! info { ($($t:tt)*) => { $crate::log::write($crate::log::Level::Info, format_args!($($t)*)) } }
/// Logs at debug level.
#[macro_export]
macro_rules! debug { ($($t:tt)*) => { $crate::log::write($crate::log::Level::Debug, format_args!($($t)*)) } }

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels_parse_and_order() {
        assert_eq!(Level::parse("WARN"), Ok(Level::Warn));
        assert_eq!(
            Level::parse("loud").unwrap_err().to_string(),
            "log level \"loud\" is unknown: use error, warn, info or debug"
        );
        assert!(Level::Error < Level::Debug);
    }
}
