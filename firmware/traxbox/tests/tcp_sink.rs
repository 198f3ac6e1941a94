//! `traxbox run --source sim --sink tcp:127.0.0.1:0`: the box says where it listens, every
//! host gets Hello first, a new host takes over (the old one is closed) and what the old one
//! asked for ends with it. Loopback only; every wait has a deadline.
#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use trax_wire::{Decoder, Msg};

/// The box, killed when the test ends however it ends.
struct BoxProcess {
    child: Child,
    lines: mpsc::Receiver<String>,
    seen: Vec<String>,
}

impl Drop for BoxProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl BoxProcess {
    fn start(sink: &str) -> BoxProcess {
        let mut child = Command::new(env!("CARGO_BIN_EXE_traxbox"))
            .args(["run", "--source", "sim", "--sink", sink, "--frames", "3000"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        BoxProcess {
            child,
            lines,
            seen: Vec::new(),
        }
    }

    /// Waits (at most `limit`) for a stderr line containing `want`.
    fn line(&mut self, want: &str, limit: Duration) -> String {
        let deadline = Instant::now() + limit;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.lines.recv_timeout(left) {
                Ok(l) => {
                    self.seen.push(l.clone());
                    if l.contains(want) {
                        return l;
                    }
                }
                Err(_) => break,
            }
        }
        panic!("no line with {want:?} within {limit:?}: {:#?}", self.seen);
    }

    /// The address from `traxbox: listening on tcp:ADDR`.
    fn listening(&mut self) -> SocketAddr {
        let l = self.line("traxbox: listening on tcp:", Duration::from_secs(30));
        l.trim_start_matches("traxbox: listening on tcp:")
            .parse()
            .unwrap()
    }
}

/// A host: a connection and a decoder.
struct Host {
    s: TcpStream,
    dec: Decoder,
    ready: VecDeque<Msg>,
    closed: bool,
}

impl Host {
    fn connect(addr: SocketAddr) -> Host {
        let s = TcpStream::connect_timeout(&addr, Duration::from_secs(2)).unwrap();
        s.set_read_timeout(Some(Duration::from_millis(100)))
            .unwrap();
        Host {
            s,
            dec: Decoder::new(),
            ready: VecDeque::new(),
            closed: false,
        }
    }

    /// The next message, waiting at most `limit`; `None` on time-out or once closed.
    fn next(&mut self, limit: Duration) -> Option<Msg> {
        let deadline = Instant::now() + limit;
        let mut buf = [0u8; 4096];
        loop {
            if let Some(m) = self.ready.pop_front() {
                return Some(m);
            }
            if self.closed || Instant::now() > deadline {
                return None;
            }
            match self.s.read(&mut buf) {
                Ok(0) => self.closed = true,
                Ok(n) => {
                    for r in self.dec.feed(&buf[..n]) {
                        self.ready.push_back(r.unwrap());
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) => {}
                Err(_) => self.closed = true,
            }
        }
    }

    /// Reads until a message `pick` accepts arrives (at most `limit`).
    fn wait_for(&mut self, limit: Duration, pick: impl Fn(&Msg) -> bool) -> Option<Msg> {
        let deadline = Instant::now() + limit;
        while let Some(left) = deadline.checked_duration_since(Instant::now()) {
            match self.next(left) {
                Some(m) if pick(&m) => return Some(m),
                Some(_) => {}
                None => return None,
            }
        }
        None
    }

    /// Whether the box closes this connection within `limit`.
    fn closed_within(&mut self, limit: Duration) -> bool {
        let deadline = Instant::now() + limit;
        while !self.closed && Instant::now() < deadline {
            self.ready.clear();
            let _ = self.next(Duration::from_millis(100));
        }
        self.closed
    }

    fn send(&mut self, msg: &Msg) {
        let mut buf = [0u8; trax_wire::MAX_PACKET];
        let packet = trax_wire::encode(msg, &mut buf).unwrap();
        self.s.write_all(packet).unwrap();
    }
}

const FIRST: Duration = Duration::from_secs(10);

#[test]
fn each_host_gets_hello_first_and_a_new_one_takes_over() {
    let mut tbox = BoxProcess::start("tcp:127.0.0.1:0");
    let addr = tbox.listening();
    assert_eq!(addr.ip().to_string(), "127.0.0.1");
    assert_ne!(addr.port(), 0, "port 0 asks for any free port");

    let mut a = Host::connect(addr);
    assert!(matches!(a.next(FIRST), Some(Msg::Hello(_))), "Hello first");
    assert!(a.wait_for(FIRST, |m| matches!(m, Msg::Frame(_))).is_some());
    a.send(&Msg::Ping(7));
    assert!(
        a.wait_for(FIRST, |m| matches!(m, Msg::Pong(7))).is_some(),
        "commands are read from the connection"
    );
    // The first host stops the frames.
    a.send(&Msg::Stop);
    let _ = a.wait_for(Duration::from_millis(500), |_| false);

    let mut b = Host::connect(addr);
    assert!(
        matches!(b.next(FIRST), Some(Msg::Hello(_))),
        "the new host's first message is Hello"
    );
    assert!(
        a.closed_within(FIRST),
        "the old host's connection is closed"
    );
    // What the old host asked for ended with it: frames stream, the Board comes at once.
    assert!(b.wait_for(FIRST, |m| matches!(m, Msg::Board(_))).is_some());
    assert!(b.wait_for(FIRST, |m| matches!(m, Msg::Frame(_))).is_some());
    tbox.line("takes over from", FIRST);

    // A host that leaves: the box waits for the next one, which gets Hello first again.
    drop(b);
    tbox.line("waiting for the next connection", FIRST);
    let mut c = Host::connect(addr);
    assert!(matches!(c.next(FIRST), Some(Msg::Hello(_))));
    assert!(c.wait_for(FIRST, |m| matches!(m, Msg::Frame(_))).is_some());
}
