//! Packet sinks: serial port, pseudo-terminal, TCP, file and stdout, opened from a
//! [`SinkSpec`].
//!
//! A serial port, a pty and a TCP connection are bidirectional: the host's commands come back
//! on the same stream, so the link hands out a reader as well as the writer. The TCP sink
//! listens for its host ([`crate::tcp`]).

use crate::spec::SinkSpec;
#[cfg(unix)]
use serialport::{SerialPort, TTYPort};
use std::fs::File;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Why a sink cannot be opened; each message names the fix.
///
/// The system's error is part of the message rather than a separate
/// [`std::error::Error::source`], so that the message names the cause on its own, in the
/// CLI's one line.
#[derive(Debug, thiserror::Error)]
pub enum SinkError {
    /// No serial device at the path.
    #[error("serial port {} does not exist: for the USB gadget load g_serial (see docs/build-guide.md), for a UART enable it in /boot/config.txt, or pass --sink serial:/dev/ttyUSB0", path.display())]
    SerialMissing {
        /// Device path.
        path: PathBuf,
    },
    /// This user may not open the serial device.
    #[error("no permission to open serial port {}: add yourself to the dialout group (`sudo usermod -aG dialout $USER`, then log in again) or install board-config/udev/99-traxbox.rules", path.display())]
    SerialPermission {
        /// Device path.
        path: PathBuf,
    },
    /// The port does not take the baud rate.
    #[error("serial port {} refused {baud} baud ({error}): use a rate the port supports, e.g. 115200 or 921600", path.display())]
    SerialBaud {
        /// Device path.
        path: PathBuf,
        /// The rate asked for.
        baud: u32,
        /// What the driver said.
        error: serialport::Error,
    },
    /// Another program holds the port.
    #[error("serial port {p} is busy: another program has it open; find it with `fuser -v {p}`", p = path.display())]
    SerialBusy {
        /// Device path.
        path: PathBuf,
    },
    /// Any other failure to open the port.
    #[error("cannot open serial port {} at {baud} baud: {error}: check it with `traxbox doctor`", path.display())]
    Serial {
        /// Device path.
        path: PathBuf,
        /// The rate asked for.
        baud: u32,
        /// What the driver said.
        error: serialport::Error,
    },
    /// The output file cannot be created.
    #[error("cannot create {}: {error}: check that the directory exists and is writable", path.display())]
    CreateFile {
        /// The file asked for.
        path: PathBuf,
        /// What the system said.
        error: io::Error,
    },
    /// A pty was asked for on a system that has none (Windows).
    #[error("a pty exists only on Linux and macOS: use --sink tcp:127.0.0.1:7319 (and trax-game --port tcp:127.0.0.1:7319)")]
    PtyUnsupported,
    /// No pseudo-terminal pair can be made.
    #[error("cannot create a pseudo-terminal: {0}: is /dev/ptmx there?")]
    PtyCreate(serialport::Error),
    /// The pseudo-terminal refused its read time-out.
    #[error("cannot configure the pseudo-terminal: {0}: check that /dev/pts is mounted, or use --sink file:PATH")]
    PtyConfigure(serialport::Error),
    /// The pseudo-terminal's master side cannot be shared with the reader.
    #[error("cannot share the pseudo-terminal: {0}: check that /dev/pts is mounted, or use --sink file:PATH")]
    PtyShare(serialport::Error),
    /// Another program (or another traxbox) already listens on the TCP port.
    #[error("cannot listen on {spec}: the port is in use: another traxbox or another program listens there; find it with `ss -ltnp 'sport = :{port}'` and stop it, or choose another port (both ends must name the same one)")]
    TcpInUse {
        /// The sink as given, `tcp:ADDRESS:PORT`.
        spec: String,
        /// The port asked for.
        port: u16,
    },
    /// The address is not one of this machine's.
    #[error("cannot listen on {spec}: {ip} is not an address of this machine: use tcp:0.0.0.0:{port} to listen on every network, or one of this machine's own addresses (`ip -brief address` lists them)")]
    TcpNotHere {
        /// The sink as given.
        spec: String,
        /// The address that is not here.
        ip: String,
        /// The port asked for.
        port: u16,
    },
    /// A port below 1024 without the privilege to use it.
    #[error("cannot listen on {spec}: ports below 1024 need root: use a port from 1024 up, e.g. tcp:0.0.0.0:7319")]
    TcpPrivileged {
        /// The sink as given.
        spec: String,
    },
    /// The host name does not resolve.
    #[error("cannot listen on {spec}: the name {host} does not resolve ({error}): give an address instead, e.g. tcp:0.0.0.0:7319 for every network")]
    TcpResolve {
        /// The sink as given.
        spec: String,
        /// The name that does not resolve.
        host: String,
        /// What the resolver said.
        error: io::Error,
    },
    /// Any other failure to listen.
    #[error("cannot listen on {spec}: {error}: check the address, or use tcp:0.0.0.0:7319")]
    TcpListen {
        /// The sink as given.
        spec: String,
        /// What the system said.
        error: io::Error,
    },
    /// The thread that takes TCP connections could not be started.
    #[error("cannot start the thread that takes TCP connections: {0}: the system is out of threads or memory; stop other programs or raise the limit (`ulimit -u`)")]
    TcpThread(io::Error),
}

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
    /// For a TCP sink: the listening socket's connections, where the daemon sets the Hello
    /// every new host gets first ([`crate::tcp::Server::set_greeting`]) and which says the
    /// address it listens on.
    pub tcp: Option<crate::tcp::Server>,
    /// Handles kept open for the link's lifetime (a pty's slave side).
    _keep: Option<Keep>,
}

/// What a link keeps open for its lifetime: a pty's slave side (Unix only).
#[cfg(unix)]
type Keep = TTYPort;
/// What a link keeps open for its lifetime: nothing where there are no ptys.
#[cfg(not(unix))]
type Keep = ();

impl Link {
    /// A link over the caller's own byte streams (an in-process host, a test's sink): `out`
    /// takes the packets, `input` (if any) gives the host's commands and should time out
    /// now and then (`TimedOut` or `WouldBlock`) so the daemon can stop.
    pub fn from_parts(
        out: Box<dyn Write + Send>,
        input: Option<Box<dyn Read + Send>>,
        name: &str,
    ) -> Link {
        Link {
            out,
            input,
            name: name.to_string(),
            pty_path: None,
            tcp: None,
            _keep: None,
        }
    }
}

/// How often a blocked read wakes to check whether the daemon is stopping.
pub const READ_TIMEOUT: Duration = Duration::from_millis(200);

/// Turns a serial-port error into a cause and a fix.
pub fn serial_error(path: &Path, baud: u32, e: serialport::Error) -> SinkError {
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
        return SinkError::SerialMissing {
            path: path.to_path_buf(),
        };
    }
    if io_kind == Some(io::ErrorKind::PermissionDenied) || text.contains("Permission denied") {
        return SinkError::SerialPermission {
            path: path.to_path_buf(),
        };
    }
    if matches!(e.kind(), serialport::ErrorKind::InvalidInput) || text.contains("baud") {
        return SinkError::SerialBaud {
            path: path.to_path_buf(),
            baud,
            error: e,
        };
    }
    if text.contains("busy") || text.contains("Device or resource busy") {
        return SinkError::SerialBusy {
            path: path.to_path_buf(),
        };
    }
    SinkError::Serial {
        path: path.to_path_buf(),
        baud,
        error: e,
    }
}

/// Opens the sink; `default_baud` is used when a serial spec names no rate.
pub fn open(spec: &SinkSpec, default_baud: u32) -> Result<Link, SinkError> {
    match spec {
        SinkSpec::Stdout => Ok(Link {
            out: Box::new(io::stdout()),
            input: None,
            name: "stdout".into(),
            pty_path: None,
            tcp: None,
            _keep: None,
        }),
        SinkSpec::File(path) => {
            let f = File::create(path).map_err(|error| SinkError::CreateFile {
                path: path.clone(),
                error,
            })?;
            Ok(Link {
                out: Box::new(io::BufWriter::with_capacity(1 << 16, f)),
                input: None,
                name: format!("file {}", path.display()),
                pty_path: None,
                tcp: None,
                _keep: None,
            })
        }
        SinkSpec::Serial { path, baud } => {
            let baud = baud.unwrap_or(default_baud);
            let port = serialport::new(path.to_string_lossy(), baud)
                .timeout(READ_TIMEOUT)
                .open_native()
                .map_err(|e| serial_error(path, baud, e))?;
            let reader = port
                .try_clone_native()
                .map_err(|e| serial_error(path, baud, e))?;
            Ok(Link {
                out: Box::new(port),
                input: Some(Box::new(reader)),
                name: format!("serial {} at {baud} baud", path.display()),
                pty_path: None,
                tcp: None,
                _keep: None,
            })
        }
        #[cfg(not(unix))]
        SinkSpec::Pty => Err(SinkError::PtyUnsupported),
        #[cfg(unix)]
        SinkSpec::Pty => {
            let (mut master, slave) = TTYPort::pair().map_err(SinkError::PtyCreate)?;
            master
                .set_timeout(READ_TIMEOUT)
                .map_err(SinkError::PtyConfigure)?;
            let reader = master.try_clone_native().map_err(SinkError::PtyShare)?;
            let path = slave.name().unwrap_or_else(|| "(unnamed pty)".into());
            Ok(Link {
                out: Box::new(master),
                input: Some(Box::new(reader)),
                name: format!("pty {path}"),
                pty_path: Some(path),
                tcp: None,
                _keep: Some(slave),
            })
        }
        SinkSpec::Tcp(addr) => {
            let mut server = crate::tcp::listen(addr)?;
            let out = server.output()?;
            let input = server.input();
            Ok(Link {
                out: Box::new(out),
                input: Some(Box::new(input)),
                name: format!("tcp {} (one host at a time)", server.local_addr()),
                pty_path: None,
                tcp: Some(server),
                _keep: None,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn pty_carries_bytes_to_its_slave() {
        let mut link = open(&SinkSpec::Pty, board_config::DEFAULT_BAUD).unwrap();
        let path = link.pty_path.clone().unwrap();
        assert!(path.starts_with("/dev/pts/"), "{path}");
        let mut host = serialport::new(&path, board_config::DEFAULT_BAUD)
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
            matches!(&e, SinkError::SerialMissing { path } if path.as_os_str() == "/dev/ttyNOPE9"),
            "{e:?}"
        );
        let e = e.to_string();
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
        assert!(matches!(e, SinkError::CreateFile { .. }), "{e:?}");
        assert!(
            e.to_string()
                .starts_with("cannot create /nonexistent/dir/x.bin: "),
            "{e}"
        );
    }
}
