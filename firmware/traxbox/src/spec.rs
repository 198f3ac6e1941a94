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
    /// A new pseudo-terminal pair; the slave path is printed for the host to open.
    Pty,
    /// A file, created or truncated (`file:PATH`).
    File(PathBuf),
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
const SINK_FORMS: &str = "use serial:/dev/ttyX, serial:/dev/ttyX@BAUD, pty, file:PATH or stdout";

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
        matches!(self, SinkSpec::Serial { .. } | SinkSpec::Pty)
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
        assert!("tcp:1234".parse::<SinkSpec>().is_err());
        assert!("serial:".parse::<SinkSpec>().is_err());
    }
}
