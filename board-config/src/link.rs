//! `[link]`: where the board's packets go, the game PC's end of the cable, and the serial
//! baud rates either side can set.

use serde::{Deserialize, Serialize};

use crate::check::Checker;

/// The serial baud rate both ends use when nothing names one: the box on its sink and
/// `trax-game --port`. Fast enough for previews beside the Frames; a USB gadget ignores it.
pub const DEFAULT_BAUD: u32 = 921_600;

/// `[link]`: where packets go.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Link {
    /// Sink: `serial:/dev/ttyX[@BAUD]`, `pty`, `file:PATH` or `stdout`
    /// (default `serial:/dev/ttyGS0`, the USB gadget serial port).
    pub sink: String,
    /// Serial baud rate when the sink does not name one, on the box and on the game PC
    /// (default [`DEFAULT_BAUD`], 921600).
    pub baud: u32,
    /// The game PC's end of the cable, which `trax-game --profile` opens when `--port` is not
    /// given, e.g. `/dev/ttyACM0` or `/dev/traxbox` (default none; the box ignores it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub port: Option<String>,
}

impl Default for Link {
    fn default() -> Self {
        Link {
            sink: "serial:/dev/ttyGS0".into(),
            baud: DEFAULT_BAUD,
            port: None,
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
    /// The baud rate the box sets on its serial sink: the `@BAUD` that `sink` names, else
    /// `baud`. The game PC's side of the same cable must use it too.
    pub fn sink_baud(&self) -> u32 {
        self.sink
            .trim()
            .strip_prefix("serial:")
            .and_then(|rest| rest.rsplit_once('@'))
            .and_then(|(_, b)| b.parse().ok())
            .unwrap_or(self.baud)
    }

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
        if let Some(port) = &self.port {
            c.check(
                "link.port",
                &format!("{port:?}"),
                !port.trim().is_empty(),
                "the game PC's serial port, e.g. \"/dev/ttyACM0\" (or leave the key out)",
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sink_names_the_baud_before_the_baud_key_does() {
        let mut link = Link::default();
        assert_eq!(link.sink_baud(), DEFAULT_BAUD);
        link.baud = 115_200;
        assert_eq!(link.sink_baud(), 115_200);
        link.sink = "serial:/dev/ttyAMA0@230400".into();
        assert_eq!(link.sink_baud(), 230_400);
        // Not a serial sink, or a suffix that is no number (the box reports that one).
        link.sink = "pty".into();
        assert_eq!(link.sink_baud(), 115_200);
        link.sink = "serial:/dev/ttyAMA0@fast".into();
        assert_eq!(link.sink_baud(), 115_200);
    }
}
