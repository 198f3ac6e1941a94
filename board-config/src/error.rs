//! Why a profile could not be used: one error type whose message names the file, the key and
//! the fix.

/// Why a profile could not be used; the message names the file, the key and the fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// The file could not be read.
    #[error("{file}: cannot read the profile: {source}: check the path (or pass --profile FILE)")]
    Read {
        /// File name as given.
        file: String,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The text is not valid TOML, or a key is unknown or has the wrong type.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// File name as given.
        file: String,
        /// 1-based line of the offending text.
        line: usize,
        /// 1-based column of the offending text.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// A value is out of range or inconsistent with another.
    #[error("{file}: {key} = {value}: expected {expected}")]
    Invalid {
        /// File name as given.
        file: String,
        /// Dotted key, e.g. `camera.width`.
        key: String,
        /// The value found, as written in TOML.
        value: String,
        /// What would be accepted.
        expected: String,
    },
}
