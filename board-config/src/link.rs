//! `[link]`: where the board's packets go, the game PC's end of the cable, the serial baud
//! rates either side can set, and the `tcp:HOST:PORT` form both ends write for a network link.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::net::{IpAddr, Ipv6Addr};

use crate::check::Checker;

/// The serial baud rate both ends use when nothing names one: the box on its sink and
/// `trax-game --port`. Fast enough for previews beside the Frames; a USB gadget ignores it.
pub const DEFAULT_BAUD: u32 = 921_600;

/// `[link]`: where packets go.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Link {
    /// Sink: `serial:/dev/ttyX[@BAUD]`, `pty`, `file:PATH`, `tcp:ADDRESS:PORT` (the box
    /// listens, e.g. `tcp:0.0.0.0:7319`) or `stdout` (default `serial:/dev/ttyGS0`, the USB
    /// gadget serial port).
    pub sink: String,
    /// Serial baud rate when the sink does not name one, on the box and on the game PC
    /// (default [`DEFAULT_BAUD`], 921600).
    pub baud: u32,
    /// The game PC's end of the link, which `trax-game --profile` opens when `--port` is not
    /// given: a serial port such as `/dev/ttyACM0` or `/dev/traxbox`, or a box on the network
    /// as `tcp:HOST:PORT`, e.g. `tcp:box.local:7319` (default none; the box ignores it).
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
        let sink_forms = "\"serial:/dev/ttyX[@BAUD]\", \"pty\", \"file:PATH\", \"tcp:ADDRESS:PORT\" (e.g. \"tcp:0.0.0.0:7319\") or \"stdout\"";
        match TcpAddr::parse_if_tcp(&self.sink) {
            Some(Err(e)) => c.check(
                "link.sink",
                &format!("{:?}", self.sink),
                false,
                &format!("{sink_forms} ({e})"),
            ),
            Some(Ok(_)) => {}
            None => c.check(
                "link.sink",
                &format!("{:?}", self.sink),
                !self.sink.trim().is_empty(),
                sink_forms,
            ),
        }
        c.check(
            "link.baud",
            &self.baud.to_string(),
            BAUD_RATES.contains(&self.baud),
            &format!("a standard baud rate: {}", baud_list()),
        );
        if let Some(port) = &self.port {
            let port_forms = "the game PC's serial port, e.g. \"/dev/ttyACM0\", or the box on the network as \"tcp:HOST:PORT\", e.g. \"tcp:box.local:7319\" (or leave the key out)";
            match TcpAddr::parse_if_tcp(port) {
                Some(Err(e)) => c.check(
                    "link.port",
                    &format!("{port:?}"),
                    false,
                    &format!("{port_forms} ({e})"),
                ),
                Some(Ok(_)) => {}
                None => c.check(
                    "link.port",
                    &format!("{port:?}"),
                    !port.trim().is_empty(),
                    port_forms,
                ),
            }
        }
    }
}

/// The TCP port of the examples and the build guide (`tcp:0.0.0.0:7319` on the box); any free
/// port works, as long as both ends name the same one.
pub const DEFAULT_TCP_PORT: u16 = 7319;

/// The accepted `tcp:` forms, for error messages.
pub const TCP_FORMS: &str = "write tcp:HOST:PORT: on the box the address to listen on, e.g. tcp:0.0.0.0:7319 (every network) or tcp:127.0.0.1:7319 (this machine only), port 0 for any free port; on the game PC the box's name or address, e.g. tcp:box.local:7319 or tcp:192.168.1.20:7319; an IPv6 address goes in brackets, e.g. tcp:[::1]:7319";

/// A network end of the link, `tcp:HOST:PORT`: the address the box listens on (its sink) or
/// the box the game PC connects to (its port). Parsing checks the form only; whether a name
/// resolves, or an address is this machine's, is found out when the socket is opened.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct TcpAddr {
    /// An IPv4 address, an IPv6 address (without its brackets) or a host name.
    pub host: String,
    /// The TCP port; 0 on the box means any free port.
    pub port: u16,
}

/// Why a `tcp:` spec does not parse; the message names what is wrong, [`TCP_FORMS`] the fix.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum TcpAddrError {
    /// Nothing after `tcp:`, or no `:PORT` at the end.
    #[error("names no port: end it with :PORT, e.g. tcp:HOST:7319")]
    NoPort,
    /// The port is not a number from 0 to 65535.
    #[error("has port {0:?}, which is not a number from 0 to 65535")]
    BadPort(String),
    /// Nothing between `tcp:` and `:PORT`.
    #[error("names no host: use tcp:0.0.0.0:PORT on the box to listen on every network")]
    NoHost,
    /// An IPv6 address without brackets (its colons would hide the port).
    #[error("has an IPv6 address without brackets: write tcp:[{0}]:PORT")]
    Ipv6NoBrackets(String),
    /// Brackets around something that is not an IPv6 address.
    #[error("has [{0}] in brackets, which is not an IPv6 address")]
    BadIpv6(String),
    /// A host that is neither an address nor a host name (letters, digits, '-' and '.').
    #[error("has host {0:?}, which is neither an IP address nor a host name (letters, digits, '-' and '.')")]
    BadHost(String),
}

impl TcpAddr {
    /// `Some` with the parsed address when `spec` is a `tcp:` form (ignoring surrounding
    /// white space), `None` when it is some other form (a serial port, a file).
    pub fn parse_if_tcp(spec: &str) -> Option<Result<TcpAddr, TcpAddrError>> {
        let rest = spec.trim().strip_prefix("tcp:")?;
        Some(Self::parse_host_port(rest))
    }

    /// Parses `HOST:PORT` (what follows `tcp:`).
    fn parse_host_port(rest: &str) -> Result<TcpAddr, TcpAddrError> {
        let (host, port) = rest.rsplit_once(':').ok_or(TcpAddrError::NoPort)?;
        if port.is_empty() {
            return Err(TcpAddrError::NoPort);
        }
        let port: u16 = port
            .parse()
            .map_err(|_| TcpAddrError::BadPort(port.to_string()))?;
        if let Some(inner) = host.strip_prefix('[') {
            let inner = inner
                .strip_suffix(']')
                .ok_or_else(|| TcpAddrError::BadIpv6(inner.to_string()))?;
            inner
                .parse::<Ipv6Addr>()
                .map_err(|_| TcpAddrError::BadIpv6(inner.to_string()))?;
            return Ok(TcpAddr {
                host: inner.to_string(),
                port,
            });
        }
        if host.is_empty() {
            return Err(TcpAddrError::NoHost);
        }
        if host.contains(':') {
            return Err(if host.parse::<Ipv6Addr>().is_ok() {
                TcpAddrError::Ipv6NoBrackets(host.to_string())
            } else {
                TcpAddrError::BadHost(host.to_string())
            });
        }
        let name_ok = host.split('.').all(|label| {
            !label.is_empty()
                && !label.starts_with('-')
                && !label.ends_with('-')
                && label
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '-' || ch == '_')
        });
        if !name_ok {
            return Err(TcpAddrError::BadHost(host.to_string()));
        }
        Ok(TcpAddr {
            host: host.to_string(),
            port,
        })
    }
}

impl std::str::FromStr for TcpAddr {
    type Err = TcpAddrError;
    /// Parses `tcp:HOST:PORT`; text without the `tcp:` prefix names no port.
    fn from_str(s: &str) -> Result<TcpAddr, TcpAddrError> {
        Self::parse_if_tcp(s).unwrap_or(Err(TcpAddrError::NoPort))
    }
}

impl fmt::Display for TcpAddr {
    /// `tcp:HOST:PORT`, an IPv6 address in brackets: the form [`TcpAddr::parse_if_tcp`] reads.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.host.parse::<IpAddr>() {
            Ok(IpAddr::V6(a)) => write!(f, "tcp:[{a}]:{}", self.port),
            _ => write!(f, "tcp:{}:{}", self.host, self.port),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tcp(s: &str) -> Result<TcpAddr, TcpAddrError> {
        TcpAddr::parse_if_tcp(s).expect("a tcp: form")
    }

    #[test]
    fn tcp_forms_parse_and_print_back() {
        for (text, host, port) in [
            ("tcp:0.0.0.0:7319", "0.0.0.0", 7319),
            ("tcp:127.0.0.1:0", "127.0.0.1", 0),
            (" tcp:box.local:7319 ", "box.local", 7319),
            ("tcp:traxbox-2:65535", "traxbox-2", 65535),
            ("tcp:[::1]:7319", "::1", 7319),
            ("tcp:[::]:80", "::", 80),
        ] {
            let a = tcp(text).unwrap();
            assert_eq!((a.host.as_str(), a.port), (host, port), "{text}");
            assert_eq!(a.to_string(), text.trim(), "{text}");
            assert_eq!(text.parse::<TcpAddr>(), Ok(a));
        }
        assert_eq!(TcpAddr::parse_if_tcp("/dev/ttyACM0"), None);
        assert_eq!(TcpAddr::parse_if_tcp("serial:/dev/ttyGS0"), None);
    }

    #[test]
    fn bad_tcp_forms_say_what_is_wrong() {
        for (text, want, words) in [
            ("tcp:", TcpAddrError::NoPort, "names no port"),
            ("tcp:box", TcpAddrError::NoPort, ":PORT"),
            ("tcp:box:", TcpAddrError::NoPort, "e.g. tcp:HOST:7319"),
            ("tcp::7319", TcpAddrError::NoHost, "tcp:0.0.0.0:PORT"),
            (
                "tcp:box:http",
                TcpAddrError::BadPort("http".into()),
                "0 to 65535",
            ),
            (
                "tcp:box:65536",
                TcpAddrError::BadPort("65536".into()),
                "\"65536\"",
            ),
            (
                "tcp:box:-1",
                TcpAddrError::BadPort("-1".into()),
                "not a number",
            ),
            (
                "tcp:::1:7319",
                TcpAddrError::Ipv6NoBrackets("::1".into()),
                "tcp:[::1]:PORT",
            ),
            (
                "tcp:[box]:7319",
                TcpAddrError::BadIpv6("box".into()),
                "not an IPv6",
            ),
            (
                "tcp:[::1:7319",
                TcpAddrError::BadIpv6("::1".into()),
                "not an IPv6",
            ),
            (
                "tcp:my box:7319",
                TcpAddrError::BadHost("my box".into()),
                "host name",
            ),
            (
                "tcp:http://box:7319",
                TcpAddrError::BadHost("http://box".into()),
                "IP address",
            ),
            (
                "tcp:box..local:7319",
                TcpAddrError::BadHost("box..local".into()),
                "neither",
            ),
        ] {
            let e = tcp(text).unwrap_err();
            assert_eq!(e, want, "{text}");
            assert!(e.to_string().contains(words), "{text}: {e}");
        }
        assert_eq!("box:7319".parse::<TcpAddr>(), Err(TcpAddrError::NoPort));
    }

    #[test]
    fn the_profile_names_a_tcp_sink_and_port_or_says_what_is_wrong() {
        let p = crate::Profile::from_toml(
            "[link]\nsink = \"tcp:0.0.0.0:7319\"\nport = \"tcp:box.local:7319\"\n",
            "p.toml",
        )
        .unwrap();
        assert_eq!(p.link.sink, "tcp:0.0.0.0:7319");
        assert_eq!(p.link.port.as_deref(), Some("tcp:box.local:7319"));
        let e = crate::Profile::from_toml("[link]\nsink = \"tcp:0.0.0.0\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("link.sink = \"tcp:0.0.0.0\"")
                && e.contains("names no port")
                && e.contains("\"tcp:ADDRESS:PORT\""),
            "{e}"
        );
        let e = crate::Profile::from_toml("[link]\nport = \"tcp:box.local:x\"\n", "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("link.port") && e.contains("\"x\"") && e.contains("tcp:box.local:7319"),
            "{e}"
        );
    }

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
