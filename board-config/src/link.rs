//! `[link]`: where the board's packets go, and the serial baud rates it can set.

use serde::{Deserialize, Serialize};

use crate::check::Checker;

/// `[link]`: where packets go.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Link {
    /// Sink: `serial:/dev/ttyX[@BAUD]`, `pty`, `file:PATH` or `stdout`
    /// (default `serial:/dev/ttyGS0`, the USB gadget serial port).
    pub sink: String,
    /// Serial baud rate when the sink does not name one (default 921600).
    pub baud: u32,
}

impl Default for Link {
    fn default() -> Self {
        Link {
            sink: "serial:/dev/ttyGS0".into(),
            baud: 921_600,
        }
    }
}

/// Baud rates Linux serial drivers set exactly.
pub const BAUD_RATES: &[u32] = &[
    9600, 19200, 38400, 57600, 115_200, 230_400, 460_800, 500_000, 576_000, 921_600, 1_000_000,
    1_152_000, 1_500_000, 2_000_000, 2_500_000, 3_000_000, 3_500_000, 4_000_000,
];

/// The accepted baud rates as one comma-separated line.
pub fn baud_list() -> String {
    BAUD_RATES
        .iter()
        .map(|b| b.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

impl Link {
    /// Reports every out-of-range `[link]` value to `c`.
    pub(crate) fn check(&self, c: &mut Checker) {
        c.check(
            "link.sink",
            &format!("{:?}", self.sink),
            !self.sink.trim().is_empty(),
            "\"serial:/dev/ttyX[@BAUD]\", \"pty\", \"file:PATH\" or \"stdout\"",
        );
        c.check(
            "link.baud",
            &self.baud.to_string(),
            BAUD_RATES.contains(&self.baud),
            &format!("a standard baud rate: {}", baud_list()),
        );
    }
}
