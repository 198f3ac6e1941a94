//! `--source` and `--sink` specifications: the text a user types, parsed into what to open.

use std::fmt;
use std::path::PathBuf;

/// Where frames come from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SourceSpec {
    /// A V4L2 camera at this device path (`v4l:/dev/video0` or just `/dev/video0`).
    V4l(PathBuf),
    /// The simulator with a named scenario (`sim` or `sim:SCENARIO`; `None` is the default).
    Sim(Option<String>),
    /// A directory of PNG frames read in name order (`dir:PATH`).
    Dir(PathBuf),
}

/// Where packets go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SinkSpec {
    /// A serial port, with a baud rate when given (`serial:/dev/ttyGS0@921600`).
    Serial {
        /// Device path.
        path: PathBuf,
        /// Baud rate from the spec; `None` takes the profile's `link.baud`.
        baud: Option<u32>,
    },
    /// A new pseudo-terminal pair; the slave path is printed for the host to open. Unix
    /// only: elsewhere opening it fails with [`crate::sink::SinkError::PtyUnsupported`].
    Pty,
    /// A file, created or truncated (`file:PATH`).
    File(PathBuf),
    /// A TCP port the box listens on for one host at a time (`tcp:ADDRESS:PORT`, e.g.
    /// `tcp:0.0.0.0:7319`; port 0 takes any free port).
    Tcp(board_config::TcpAddr),
    /// Standard output (binary packets; redirect it).
    Stdout,
}

/// A spec that does not parse; the message shows the accepted forms.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SpecError(pub String);

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SpecError {}

const SOURCE_FORMS: &str = "use v4l:/dev/videoN, sim, sim:SCENARIO or dir:PATH";
const SINK_FORMS: &str = "use serial:/dev/ttyX, serial:/dev/ttyX@BAUD, pty, file:PATH, tcp:ADDRESS:PORT (e.g. tcp:0.0.0.0:7319) or stdout";

impl std::str::FromStr for SourceSpec {
    type Err = SpecError;
    fn from_str(s: &str) -> Result<Self, SpecError> {
        let s = s.trim();
        let bad = |why: &str| SpecError(format!("source {s:?} {why}: {SOURCE_FORMS}"));
        if s.starts_with("/dev/") {
            return Ok(SourceSpec::V4l(PathBuf::from(s)));
        }
        let (kind, rest) = match s.split_once(':') {
            Some((k, r)) => (k, Some(r)),
            None => (s, None),
        };
        match (kind, rest) {
            ("v4l", Some(p)) if !p.is_empty() => Ok(SourceSpec::V4l(PathBuf::from(p))),
            ("v4l", _) => Err(bad("names no device")),
            ("sim", None) => Ok(SourceSpec::Sim(None)),
            ("sim", Some(n)) if !n.is_empty() => Ok(SourceSpec::Sim(Some(n.to_string()))),
            ("sim", Some(_)) => Err(bad("has an empty scenario name")),
            ("dir", Some(p)) if !p.is_empty() => Ok(SourceSpec::Dir(PathBuf::from(p))),
            ("dir", _) => Err(bad("names no directory")),
            _ => Err(bad("is not a known source")),
        }
    }
}

impl std::str::FromStr for SinkSpec {
    type Err = SpecError;
    fn from_str(s: &str) -> Result<Self, SpecError> {
        let s = s.trim();
        let bad = |why: String| SpecError(format!("sink {s:?} {why}: {SINK_FORMS}"));
        if s == "pty" {
            return Ok(SinkSpec::Pty);
        }
        if s == "stdout" || s == "-" {
            return Ok(SinkSpec::Stdout);
        }
        if let Some(tcp) = board_config::TcpAddr::parse_if_tcp(s) {
            return tcp
                .map(SinkSpec::Tcp)
                .map_err(|e| SpecError(format!("sink {s:?} {e}: {}", board_config::TCP_FORMS)));
        }
        if let Some(p) = s.strip_prefix("file:") {
            if p.is_empty() {
                return Err(bad("names no file".into()));
            }
            return Ok(SinkSpec::File(PathBuf::from(p)));
        }
        if let Some(rest) = s.strip_prefix("serial:") {
            let (path, baud) = match rest.rsplit_once('@') {
                Some((p, b)) => {
                    let baud: u32 = b
                        .parse()
                        .map_err(|_| bad(format!("has baud rate {b:?}, which is not a number")))?;
                    if !board_config::BAUD_RATES.contains(&baud) {
                        return Err(SpecError(format!(
                            "sink {s:?} asks for {baud} baud, which serial drivers do not set exactly: use one of {}",
                            board_config::baud_list()
                        )));
                    }
                    (p, Some(baud))
                }
                None => (rest, None),
            };
            if path.is_empty() {
                return Err(bad("names no port".into()));
            }
            return Ok(SinkSpec::Serial {
                path: PathBuf::from(path),
                baud,
            });
        }
        Err(bad("is not a known sink".into()))
    }
}

impl SinkSpec {
    /// Whether the host can talk back on this sink (commands such as Ping and SetConfig).
    pub fn is_bidirectional(&self) -> bool {
        matches!(
            self,
            SinkSpec::Serial { .. } | SinkSpec::Pty | SinkSpec::Tcp(_)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_parse() {
        assert_eq!(
            "v4l:/dev/video2".parse::<SourceSpec>().unwrap(),
            SourceSpec::V4l("/dev/video2".into())
        );
        assert_eq!(
            "/dev/video0".parse::<SourceSpec>().unwrap(),
            SourceSpec::V4l("/dev/video0".into())
        );
        assert_eq!("sim".parse::<SourceSpec>().unwrap(), SourceSpec::Sim(None));
        assert_eq!(
            "sim:dark-table".parse::<SourceSpec>().unwrap(),
            SourceSpec::Sim(Some("dark-table".into()))
        );
        assert_eq!(
            "dir:frames".parse::<SourceSpec>().unwrap(),
            SourceSpec::Dir("frames".into())
        );
        let e = "webcam".parse::<SourceSpec>().unwrap_err().0;
        assert!(e.contains("\"webcam\" is not a known source") && e.contains("v4l:/dev/videoN"));
        assert!("v4l:".parse::<SourceSpec>().is_err());
    }

    #[test]
    fn sinks_parse() {
        assert_eq!(
            "serial:/dev/ttyGS0@115200".parse::<SinkSpec>().unwrap(),
            SinkSpec::Serial {
                path: "/dev/ttyGS0".into(),
                baud: Some(115_200)
            }
        );
        assert_eq!(
            "serial:/dev/ttyAMA0".parse::<SinkSpec>().unwrap(),
            SinkSpec::Serial {
                path: "/dev/ttyAMA0".into(),
                baud: None
            }
        );
        assert_eq!("pty".parse::<SinkSpec>().unwrap(), SinkSpec::Pty);
        assert_eq!(
            "file:/tmp/x.bin".parse::<SinkSpec>().unwrap(),
            SinkSpec::File("/tmp/x.bin".into())
        );
        let e = "serial:/dev/ttyUSB0@115201"
            .parse::<SinkSpec>()
            .unwrap_err()
            .0;
        assert!(e.contains("115201 baud") && e.contains("115200"), "{e}");
        let e = "serial:/dev/ttyUSB0@fast"
            .parse::<SinkSpec>()
            .unwrap_err()
            .0;
        assert!(e.contains("not a number"), "{e}");
        assert!("serial:".parse::<SinkSpec>().is_err());
        let e = "ttyGS0".parse::<SinkSpec>().unwrap_err().0;
        assert!(
            e.contains("is not a known sink") && e.contains("tcp:ADDRESS:PORT"),
            "{e}"
        );
    }

    #[test]
    fn tcp_sinks_parse_and_bad_ones_name_the_forms() {
        for (text, host, port) in [
            ("tcp:0.0.0.0:7319", "0.0.0.0", 7319),
            ("tcp:127.0.0.1:0", "127.0.0.1", 0),
            ("tcp:[::]:7319", "::", 7319),
            ("tcp:localhost:7319", "localhost", 7319),
        ] {
            let spec = text.parse::<SinkSpec>().unwrap();
            assert_eq!(
                spec,
                SinkSpec::Tcp(board_config::TcpAddr {
                    host: host.into(),
                    port
                }),
                "{text}"
            );
            assert!(spec.is_bidirectional());
        }
        for (text, why) in [
            ("tcp:1234", "names no port"),
            ("tcp:0.0.0.0", "names no port"),
            ("tcp::7319", "names no host"),
            (
                "tcp:0.0.0.0:99999",
                "has port \"99999\", which is not a number from 0 to 65535",
            ),
            ("tcp:::1:7319", "has an IPv6 address without brackets"),
            (
                "tcp:box local:7319",
                "has host \"box local\", which is neither an IP address",
            ),
        ] {
            let e = text.parse::<SinkSpec>().unwrap_err().0;
            assert!(
                e.starts_with(&format!("sink {text:?} {why}")) && e.contains("tcp:0.0.0.0:7319"),
                "{text}: {e}"
            );
        }
    }
}
