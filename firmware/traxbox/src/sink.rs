//! Packet sinks: serial port, pseudo-terminal, file and stdout, opened from a [`SinkSpec`].
//!
//! A serial port and a pty are bidirectional: the host's commands come back on the same
//! device, so the link hands out a reader as well as the writer.

use crate::spec::SinkSpec;
use serialport::{SerialPort, TTYPort};
use std::fs::File;
use std::io::{self, Read, Write};
use std::path::Path;
use std::time::Duration;

/// An opened sink.
pub struct Link {
    /// Where packets are written (given to the writer thread).
    pub out: Box<dyn Write + Send>,
    /// Where host commands are read from (serial and pty only); reads time out regularly.
    pub input: Option<Box<dyn Read + Send>>,
    /// Human-readable description, e.g. `serial /dev/ttyGS0 at 921600 baud`.
    pub name: String,
    /// For a pty: the slave path the host opens.
    pub pty_path: Option<String>,
    /// Handles kept open for the link's lifetime (a pty's slave side).
    _keep: Option<TTYPort>,
}

/// How often a blocked read wakes to check whether the daemon is stopping.
const READ_TIMEOUT: Duration = Duration::from_millis(200);

/// Turns a serial-port error into a cause and a fix.
pub fn serial_error(path: &Path, baud: u32, e: &serialport::Error) -> String {
    let p = path.display();
    let text = e.to_string();
    let io_kind = match e.kind() {
        serialport::ErrorKind::Io(k) => Some(k),
        _ => None,
    };
    if (matches!(e.kind(), serialport::ErrorKind::NoDevice)
        || io_kind == Some(io::ErrorKind::NotFound)
        || text.contains("No such file"))
        && !path.exists()
    {
        {
            return format!(
                "serial port {p} does not exist: for the USB gadget load g_serial (see docs/build-guide.md), for a UART enable it in /boot/config.txt, or pass --sink serial:/dev/ttyUSB0"
            );
        }
    }
    if io_kind == Some(io::ErrorKind::PermissionDenied) || text.contains("Permission denied") {
        return format!(
            "no permission to open serial port {p}: add yourself to the dialout group (`sudo usermod -aG dialout $USER`, then log in again) or install board-config/udev/99-traxbox.rules"
        );
    }
    if matches!(e.kind(), serialport::ErrorKind::InvalidInput) || text.contains("baud") {
        return format!(
            "serial port {p} refused {baud} baud ({text}): use a rate the port supports, e.g. 115200 or 921600"
        );
    }
    if text.contains("busy") || text.contains("Device or resource busy") {
        return format!(
            "serial port {p} is busy: another program has it open; find it with `fuser -v {p}`"
        );
    }
    format!("cannot open serial port {p} at {baud} baud: {text}: check it with `traxbox doctor`")
}

/// Opens the sink; `default_baud` is used when a serial spec names no rate.
pub fn open(spec: &SinkSpec, default_baud: u32) -> Result<Link, String> {
    match spec {
        SinkSpec::Stdout => Ok(Link {
            out: Box::new(io::stdout()),
            input: None,
            name: "stdout".into(),
            pty_path: None,
            _keep: None,
        }),
        SinkSpec::File(path) => {
            let f = File::create(path).map_err(|e| {
                format!(
                    "cannot create {}: {e}: check that the directory exists and is writable",
                    path.display()
                )
            })?;
            Ok(Link {
                out: Box::new(io::BufWriter::with_capacity(1 << 16, f)),
                input: None,
                name: format!("file {}", path.display()),
                pty_path: None,
                _keep: None,
            })
        }
        SinkSpec::Serial { path, baud } => {
            let baud = baud.unwrap_or(default_baud);
            let port = serialport::new(path.to_string_lossy(), baud)
                .timeout(READ_TIMEOUT)
                .open_native()
                .map_err(|e| serial_error(path, baud, &e))?;
            let reader = port
                .try_clone_native()
                .map_err(|e| serial_error(path, baud, &e))?;
            Ok(Link {
                out: Box::new(port),
                input: Some(Box::new(reader)),
                name: format!("serial {} at {baud} baud", path.display()),
                pty_path: None,
                _keep: None,
            })
        }
        SinkSpec::Pty => {
            let (mut master, slave) = TTYPort::pair().map_err(|e| {
                format!("cannot create a pseudo-terminal: {e}: is /dev/ptmx there?")
            })?;
            master
                .set_timeout(READ_TIMEOUT)
                .map_err(|e| format!("cannot configure the pseudo-terminal: {e}"))?;
            let reader = master
                .try_clone_native()
                .map_err(|e| format!("cannot share the pseudo-terminal: {e}"))?;
            let path = slave.name().unwrap_or_else(|| "(unnamed pty)".into());
            Ok(Link {
                out: Box::new(master),
                input: Some(Box::new(reader)),
                name: format!("pty {path}"),
                pty_path: Some(path),
                _keep: Some(slave),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pty_carries_bytes_to_its_slave() {
        let mut link = open(&SinkSpec::Pty, 921_600).unwrap();
        let path = link.pty_path.clone().unwrap();
        assert!(path.starts_with("/dev/pts/"), "{path}");
        let mut host = serialport::new(&path, 921_600)
            .timeout(Duration::from_secs(1))
            .open_native()
            .unwrap();
        link.out.write_all(&[1, 2, 3, 0]).unwrap();
        link.out.flush().unwrap();
        let mut got = [0u8; 4];
        host.read_exact(&mut got).unwrap();
        assert_eq!(got, [1, 2, 3, 0]);
        host.write_all(&[9, 8]).unwrap();
        let mut back = [0u8; 2];
        link.input.as_mut().unwrap().read_exact(&mut back).unwrap();
        assert_eq!(back, [9, 8]);
    }

    #[test]
    fn missing_port_says_how_to_get_one() {
        let spec = SinkSpec::Serial {
            path: "/dev/ttyNOPE9".into(),
            baud: None,
        };
        let e = open(&spec, 115_200).err().unwrap();
        assert!(
            e.contains("/dev/ttyNOPE9 does not exist") && e.contains("g_serial"),
            "{e}"
        );
    }

    #[test]
    fn file_in_missing_directory() {
        let e = open(&SinkSpec::File("/nonexistent/dir/x.bin".into()), 0)
            .err()
            .unwrap();
        assert!(e.contains("cannot create /nonexistent/dir/x.bin"), "{e}");
    }
}
