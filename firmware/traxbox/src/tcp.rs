//! The TCP sink: the box listens, one host at a time, and the newest connection takes over.
//!
//! A network link is a serial cable that can be plugged in from anywhere: the byte stream on
//! a connection is the one the serial port carries (docs/wire.md), and the parts follow the
//! serial sink's. [`TcpOut`] is the writer thread's end (it owns the connection as it owns a
//! serial port; the writer's queue drops Frames when the network is slow, as for a slow UART),
//! [`TcpIn`] the reader thread's (host commands), and a thread of their own takes
//! connections. A host that connects gets the greeting first (the daemon's Hello, set with
//! [`Server::set_greeting`]), before any packet the writer sends; the host it replaces is
//! disconnected, and the reader hands the daemon a [`NewHost`] mark before the new host's
//! first byte, so that what the old host asked for (Stop, previews) ends with it.
//!
//! Nothing here can stall the capture loop: a connection that takes no byte for
//! [`WRITE_TIMEOUT`] is dropped, and the writer only ever waits for the connection it writes.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::Duration;

use board_config::TcpAddr;

use crate::sink::SinkError;

/// How often the listening thread looks for a new connection (and for the stop flag).
pub const ACCEPT_POLL: Duration = Duration::from_millis(20);

/// A host that takes no byte for this long is taken for gone and disconnected (a Wi-Fi link
/// that dropped without a word); the packets queued meanwhile are dropped by the writer.
pub const WRITE_TIMEOUT: Duration = Duration::from_secs(2);

/// The connection packets go to now.
struct Conn {
    /// Numbered from 1 in the order they were accepted.
    id: u64,
    stream: TcpStream,
}

/// What the listening thread, the writer and the reader share.
struct Shared {
    /// The current connection. The writer holds the lock for the length of one packet, so
    /// a new host's greeting can never land inside a packet.
    current: Mutex<Option<Conn>>,
    /// A second handle on the current connection, to disconnect it while the writer is
    /// blocked in a write to it.
    closer: Mutex<Option<(u64, TcpStream)>>,
    /// The bytes a new connection gets first; no connection is taken before they are set.
    greeting: Mutex<Option<Vec<u8>>>,
    /// Connections taken so far (the last one's number).
    accepted: AtomicU64,
    stop: AtomicBool,
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // The guarded values are plain handles; a thread that panicked holding one left nothing
    // half-done that matters.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Shared {
    /// Disconnects connection `id` if it is still the current one, saying why.
    fn lose(&self, id: u64, why: &str) {
        let mut closer = lock(&self.closer);
        if closer.as_ref().is_some_and(|(k, _)| *k == id) {
            if let Some((_, s)) = closer.take() {
                let peer = s
                    .peer_addr()
                    .map_or_else(|_| "the host".to_string(), |p| format!("host {p}"));
                let _ = s.shutdown(Shutdown::Both);
                crate::info!("{peer} disconnected ({why}); waiting for the next connection");
            }
        }
    }
}

/// A bound listening socket and its connections; hand [`Server::output`] to the writer and
/// [`Server::input`] to the reader.
pub struct Server {
    shared: Arc<Shared>,
    local: SocketAddr,
    listener: Option<TcpListener>,
}

impl std::fmt::Debug for Server {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Server")
            .field("local", &self.local)
            .finish()
    }
}

/// Binds `addr`; a host name is resolved first. Every failure says what to change.
pub fn listen(addr: &TcpAddr) -> Result<Server, SinkError> {
    let text = addr.to_string();
    let candidates: Vec<SocketAddr> = (addr.host.as_str(), addr.port)
        .to_socket_addrs()
        .map_err(|error| SinkError::TcpResolve {
            spec: text.clone(),
            host: addr.host.clone(),
            error,
        })?
        .collect();
    let Some(first) = candidates.first().copied() else {
        return Err(SinkError::TcpResolve {
            spec: text,
            host: addr.host.clone(),
            error: io::Error::new(io::ErrorKind::NotFound, "no address"),
        });
    };
    let listener = TcpListener::bind(&candidates[..]).map_err(|e| bind_error(addr, first, e))?;
    let local = listener
        .local_addr()
        .map_err(|error| SinkError::TcpListen {
            spec: text.clone(),
            error,
        })?;
    listener
        .set_nonblocking(true)
        .map_err(|error| SinkError::TcpListen { spec: text, error })?;
    Ok(Server {
        shared: Arc::new(Shared {
            current: Mutex::new(None),
            closer: Mutex::new(None),
            greeting: Mutex::new(None),
            accepted: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        }),
        local,
        listener: Some(listener),
    })
}

/// Turns a failed bind into a cause and a fix.
fn bind_error(addr: &TcpAddr, at: SocketAddr, error: io::Error) -> SinkError {
    let spec = addr.to_string();
    match error.kind() {
        io::ErrorKind::AddrInUse => SinkError::TcpInUse {
            spec,
            port: addr.port,
        },
        io::ErrorKind::AddrNotAvailable => SinkError::TcpNotHere {
            spec,
            ip: at.ip().to_string(),
            port: addr.port,
        },
        io::ErrorKind::PermissionDenied if addr.port < 1024 => SinkError::TcpPrivileged { spec },
        _ => SinkError::TcpListen { spec, error },
    }
}

impl Server {
    /// The address it listens on (with the port picked when 0 was asked for).
    pub fn local_addr(&self) -> SocketAddr {
        self.local
    }

    /// Sets the packet each new connection gets first (the daemon's Hello). Until it is set,
    /// hosts wait in the listen queue.
    pub fn set_greeting(&self, packet: &[u8]) {
        *lock(&self.shared.greeting) = Some(packet.to_vec());
    }

    /// Connections taken so far.
    pub fn accepted(&self) -> u64 {
        self.shared.accepted.load(Ordering::Relaxed)
    }

    /// A handle that keeps counting connections after the server is handed to the daemon
    /// (an in-process host waits on it for its own connection to be taken).
    pub fn watch(&self) -> Watch {
        Watch {
            shared: Arc::clone(&self.shared),
        }
    }

    /// The reader's end: host bytes from the current connection (see [`TcpIn`]).
    pub fn input(&self) -> TcpIn {
        TcpIn {
            shared: Arc::clone(&self.shared),
            conn: None,
        }
    }

    /// Starts the thread that takes connections and returns the writer's end; dropping it
    /// stops that thread, closes the listening socket and disconnects the host.
    pub fn output(&mut self) -> Result<TcpOut, SinkError> {
        let Some(listener) = self.listener.take() else {
            return Err(SinkError::TcpThread(io::Error::other(
                "the connection thread is already running",
            )));
        };
        let shared = Arc::clone(&self.shared);
        let thread = std::thread::Builder::new()
            .name("traxbox-accept".into())
            .spawn(move || accept_loop(&shared, &listener))
            .map_err(SinkError::TcpThread)?;
        Ok(TcpOut {
            shared: Arc::clone(&self.shared),
            thread: Some(thread),
        })
    }
}

/// A cheap, shareable view of a [`Server`]'s connection count ([`Server::watch`]).
#[derive(Clone)]
pub struct Watch {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for Watch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Watch")
            .field("accepted", &self.accepted())
            .finish()
    }
}

impl Watch {
    /// Connections taken so far (as [`Server::accepted`]); a host that has been counted
    /// has had its greeting and gets every packet written after.
    pub fn accepted(&self) -> u64 {
        self.shared.accepted.load(Ordering::Relaxed)
    }
}

/// Takes connections until told to stop.
fn accept_loop(shared: &Shared, listener: &TcpListener) {
    let mut failing = false;
    while !shared.stop.load(Ordering::Relaxed) {
        if lock(&shared.greeting).is_none() {
            std::thread::sleep(ACCEPT_POLL);
            continue;
        }
        match listener.accept() {
            Ok((stream, peer)) => {
                failing = false;
                take_over(shared, stream, peer);
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => std::thread::sleep(ACCEPT_POLL),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => {
                // Out of file descriptors, or a connection reset before it was taken: say it
                // once and keep listening.
                if !failing {
                    crate::warn!("cannot take a TCP connection: {e}; still listening");
                    failing = true;
                }
                std::thread::sleep(ACCEPT_POLL * 10);
            }
        }
    }
    if let Some((_, s)) = lock(&shared.closer).take() {
        let _ = s.shutdown(Shutdown::Both);
    }
}

/// Makes `stream` the current connection: the old host is disconnected, then the new one
/// gets the greeting before anything the writer sends.
fn take_over(shared: &Shared, stream: TcpStream, peer: SocketAddr) {
    let setup = || -> io::Result<(TcpStream, TcpStream)> {
        // An accepted socket inherits the listener's non-blocking mode on some systems.
        stream.set_nonblocking(false)?;
        stream.set_nodelay(true)?;
        stream.set_write_timeout(Some(WRITE_TIMEOUT))?;
        stream.set_read_timeout(Some(crate::sink::READ_TIMEOUT))?;
        Ok((stream.try_clone()?, stream.try_clone()?))
    };
    let (closer, mut first) = match setup() {
        Ok(s) => s,
        Err(e) => {
            crate::warn!("cannot set up the connection from {peer}: {e}; it is closed");
            return;
        }
    };
    let greeting = lock(&shared.greeting).clone().unwrap_or_default();
    let id = shared.accepted.load(Ordering::Relaxed) + 1;
    // The old host goes first, so that a writer blocked on it lets go of `current` at once.
    let old = lock(&shared.closer).take();
    let was = old.as_ref().and_then(|(_, s)| s.peer_addr().ok());
    if let Some((_, s)) = old {
        let _ = s.shutdown(Shutdown::Both);
    }
    // Holding `current` (lock order: `current`, then `closer`), so the writer cannot send
    // anything before the greeting.
    let mut current = lock(&shared.current);
    *current = None;
    if let Err(e) = first.write_all(&greeting) {
        crate::warn!("host {peer} connected but did not take the Hello ({e}); it is closed");
        let _ = first.shutdown(Shutdown::Both);
        return;
    }
    *current = Some(Conn { id, stream });
    *lock(&shared.closer) = Some((id, closer));
    shared.accepted.store(id, Ordering::Relaxed);
    drop(current);
    match was {
        Some(was) => crate::info!("host {peer} connected and takes over from {was}"),
        None => crate::info!("host {peer} connected"),
    }
}

/// The writer thread's end of the TCP sink: each `write` goes whole to the current host.
///
/// With no host connected a write fails with [`io::ErrorKind::NotConnected`], which the
/// writer counts as unheard; a write the host does not take within [`WRITE_TIMEOUT`], or
/// any other failure, disconnects it.
pub struct TcpOut {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl Write for TcpOut {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut current = lock(&self.shared.current);
        let Some(conn) = current.as_mut() else {
            return Err(io::Error::new(
                io::ErrorKind::NotConnected,
                "no host is connected",
            ));
        };
        match conn.stream.write_all(buf) {
            Ok(()) => Ok(buf.len()),
            Err(e) => {
                let id = conn.id;
                let why = match e.kind() {
                    io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut => format!(
                        "it took nothing for {} s: the network may be down",
                        WRITE_TIMEOUT.as_secs()
                    ),
                    _ => e.to_string(),
                };
                *current = None;
                drop(current);
                self.shared.lose(id, &why);
                Err(io::Error::new(io::ErrorKind::NotConnected, why))
            }
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Drop for TcpOut {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            // The thread wakes within ACCEPT_POLL; joining frees the port for a restart.
            let _ = t.join();
        }
        *lock(&self.shared.current) = None;
    }
}

/// Marks the start of a new host's bytes in [`TcpIn`]'s stream (see [`is_new_host`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NewHost;

impl std::fmt::Display for NewHost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a new host connected")
    }
}

impl std::error::Error for NewHost {}

/// Whether a read error is [`TcpIn`]'s mark that the bytes after it are a new host's.
pub fn is_new_host(e: &io::Error) -> bool {
    e.get_ref().is_some_and(|inner| inner.is::<NewHost>())
}

/// The reader thread's end of the TCP sink: host commands from the current connection.
///
/// A read waits at most [`crate::sink::READ_TIMEOUT`] (then fails with a time-out, as a
/// serial port's does); when another host has taken over it fails once with [`NewHost`]
/// (see [`is_new_host`]) before that host's first byte, so that a command cut short on the
/// old connection is not joined to the new one's. A host that closes its end is
/// disconnected here.
pub struct TcpIn {
    shared: Arc<Shared>,
    /// The connection being read and its number.
    conn: Option<(u64, TcpStream)>,
}

impl TcpIn {
    fn timed_out() -> io::Error {
        io::Error::new(io::ErrorKind::TimedOut, "no host byte yet")
    }
}

impl Read for TcpIn {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let now = {
            let closer = lock(&self.shared.closer);
            match closer.as_ref() {
                Some((id, s)) if self.conn.as_ref().is_none_or(|(k, _)| k != id) => {
                    Some(s.try_clone().map(|s| (*id, s)))
                }
                Some(_) => None,
                None => {
                    self.conn = None;
                    Some(Err(Self::timed_out()))
                }
            }
        };
        match now {
            Some(Ok(conn)) => {
                self.conn = Some(conn);
                return Err(io::Error::other(NewHost));
            }
            Some(Err(e)) => {
                if e.kind() == io::ErrorKind::TimedOut {
                    std::thread::sleep(crate::sink::READ_TIMEOUT);
                }
                return Err(e);
            }
            None => {}
        }
        let Some((id, stream)) = self.conn.as_mut() else {
            return Err(Self::timed_out());
        };
        match stream.read(buf) {
            Ok(0) => {
                let id = *id;
                self.conn = None;
                self.shared.lose(id, "the host closed the connection");
                Err(Self::timed_out())
            }
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::WouldBlock
                        | io::ErrorKind::TimedOut
                        | io::ErrorKind::Interrupted
                ) =>
            {
                Err(Self::timed_out())
            }
            Err(e) => {
                let id = *id;
                self.conn = None;
                self.shared.lose(id, &e.to_string());
                Err(Self::timed_out())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Instant;

    fn loopback() -> (Server, TcpOut, TcpIn) {
        let addr = TcpAddr {
            host: "127.0.0.1".into(),
            port: 0,
        };
        let mut server = listen(&addr).unwrap();
        server.set_greeting(b"HELLO");
        let out = server.output().unwrap();
        let input = server.input();
        (server, out, input)
    }

    fn connect(server: &Server) -> TcpStream {
        let s = TcpStream::connect_timeout(&server.local_addr(), Duration::from_secs(2)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
        s
    }

    /// Waits (at most 2 s) until `n` connections have been taken.
    fn wait_accepted(server: &Server, n: u64) {
        let deadline = Instant::now() + Duration::from_secs(2);
        while server.accepted() < n {
            assert!(Instant::now() < deadline, "connection {n} not taken");
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    fn read_n(s: &mut TcpStream, n: usize) -> Vec<u8> {
        let mut got = vec![0u8; n];
        s.read_exact(&mut got).unwrap();
        got
    }

    #[test]
    fn a_second_host_gets_the_greeting_first_and_the_first_is_closed() {
        let (server, mut out, _input) = loopback();
        assert_eq!(
            out.write(b"lost").unwrap_err().kind(),
            io::ErrorKind::NotConnected
        );
        let mut a = connect(&server);
        assert_eq!(read_n(&mut a, 5), b"HELLO");
        wait_accepted(&server, 1);
        out.write_all(b"one").unwrap();
        assert_eq!(read_n(&mut a, 3), b"one");

        let mut b = connect(&server);
        assert_eq!(read_n(&mut b, 5), b"HELLO", "the new host's first bytes");
        wait_accepted(&server, 2);
        out.write_all(b"two").unwrap();
        assert_eq!(read_n(&mut b, 3), b"two");
        // The old host's connection is closed: its read ends, nothing more comes.
        let mut rest = [0u8; 8];
        assert_eq!(a.read(&mut rest).unwrap_or(0), 0);
    }

    #[test]
    fn the_reader_marks_a_new_host_before_its_first_byte() {
        let (server, _out, mut input) = loopback();
        let mut buf = [0u8; 16];
        // No host: a read times out, as a serial port's does.
        let e = input.read(&mut buf).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::TimedOut);
        let mut a = connect(&server);
        wait_accepted(&server, 1);
        a.write_all(b"\x00cmd").unwrap();
        assert!(is_new_host(&input.read(&mut buf).unwrap_err()));
        let mut got = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(2);
        while got.len() < 4 && Instant::now() < deadline {
            if let Ok(n) = input.read(&mut buf) {
                got.extend_from_slice(&buf[..n]);
            }
        }
        assert_eq!(got, b"\x00cmd");

        let mut b = connect(&server);
        wait_accepted(&server, 2);
        b.write_all(b"new").unwrap();
        let mut marks = 0;
        let mut got = Vec::new();
        let deadline = Instant::now() + Duration::from_secs(2);
        while got.len() < 3 && Instant::now() < deadline {
            match input.read(&mut buf) {
                Ok(n) => got.extend_from_slice(&buf[..n]),
                Err(e) if is_new_host(&e) => {
                    assert!(got.is_empty(), "the mark comes before the new host's bytes");
                    marks += 1;
                }
                Err(_) => {}
            }
        }
        assert_eq!((marks, got.as_slice()), (1, &b"new"[..]));
    }

    #[test]
    fn a_host_that_closes_is_disconnected_and_the_next_one_served() {
        let (server, mut out, mut input) = loopback();
        let a = connect(&server);
        wait_accepted(&server, 1);
        drop(a);
        // The reader sees the end of the connection and lets it go.
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut buf = [0u8; 4];
        while lock(&server.shared.closer).is_some() {
            assert!(Instant::now() < deadline, "the closed connection is kept");
            let _ = input.read(&mut buf);
        }
        // The writer then has no host, until the next one comes.
        let deadline = Instant::now() + Duration::from_secs(2);
        while out.write(b"x").is_ok() {
            assert!(
                Instant::now() < deadline,
                "writes to a closed host still succeed"
            );
        }
        let mut b = connect(&server);
        assert_eq!(read_n(&mut b, 5), b"HELLO");
        wait_accepted(&server, 2);
        out.write_all(b"y").unwrap();
        assert_eq!(read_n(&mut b, 1), b"y");
    }

    #[test]
    fn dropping_the_writer_frees_the_port_and_closes_the_host() {
        let (server, out, _input) = loopback();
        let addr = server.local_addr();
        let mut a = connect(&server);
        assert_eq!(read_n(&mut a, 5), b"HELLO");
        drop(out);
        let mut rest = [0u8; 8];
        assert_eq!(a.read(&mut rest).unwrap_or(0), 0);
        // The box restarting on the same port.
        let again = TcpAddr {
            host: "127.0.0.1".into(),
            port: addr.port(),
        };
        let restarted = listen(&again).unwrap();
        assert_eq!(restarted.local_addr(), addr);
    }

    #[test]
    fn a_port_in_use_says_so_and_how_to_find_the_owner() {
        let taken = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = taken.local_addr().unwrap().port();
        let e = listen(&TcpAddr {
            host: "127.0.0.1".into(),
            port,
        })
        .unwrap_err();
        assert!(matches!(e, SinkError::TcpInUse { .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.contains(&format!("tcp:127.0.0.1:{port}"))
                && e.contains("in use")
                && e.contains(&format!("sport = :{port}")),
            "{e}"
        );
    }

    #[test]
    fn an_address_of_another_machine_says_to_listen_on_every_network() {
        // 192.0.2.1 is TEST-NET-1: never this machine's; binding it sends nothing anywhere.
        let e = listen(&TcpAddr {
            host: "192.0.2.1".into(),
            port: 7319,
        })
        .unwrap_err();
        assert!(matches!(e, SinkError::TcpNotHere { .. }), "{e:?}");
        assert!(e.to_string().contains("tcp:0.0.0.0:7319"), "{e}");
    }
}
