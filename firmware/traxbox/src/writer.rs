//! The sending thread: packets in through a bounded queue, bytes out to the sink.
//!
//! Capture must never wait for a slow link, so [`Writer::push`] only copies the packet into a
//! slot allocated at start-up and returns. When every slot is taken, the oldest preview packet
//! gives way first, then the oldest droppable packet (a Frame), and each is counted; Hello,
//! Board, Stats and Log are kept. The thread
//! swaps the slot's buffer with its own before writing, so neither side allocates per packet.

use std::io::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Whether a queued packet may be dropped when the link falls behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Priority {
    /// A frame: a newer one supersedes it.
    Droppable,
    /// A message the host needs (Hello, Board, Stats, Log, answers to commands).
    Keep,
    /// A preview chunk or its Setup: the first to go when the queue is full (Frames go first;
    /// the host reports the preview incomplete and the next one starts clean).
    Preview,
}

/// What happened to a pushed packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Queued with room to spare.
    Queued,
    /// Queued; an older preview packet or frame was dropped to make room.
    DroppedOldest,
    /// Not queued: the queue held only packets that must be kept (or, for a preview packet,
    /// only Frames and kept packets), or it is larger than a slot.
    Rejected,
}

/// Counters shared between the loop and the writer thread (all since start).
#[derive(Debug, Default)]
pub struct WriterCounters {
    /// Bytes written to the sink.
    pub bytes: AtomicU64,
    /// Packets written.
    pub packets: AtomicU64,
    /// Frames dropped from the queue because the link was slower than the camera.
    pub dropped: AtomicU64,
    /// Preview packets dropped from the queue to make room (each loses its preview).
    pub previews_dropped: AtomicU64,
    /// Packets the sink refused (write errors).
    pub write_errors: AtomicU64,
    /// Packets that went to no one: a TCP sink between two hosts (the sink's write failed
    /// with `NotConnected`). Not errors: the box keeps tracking for the next host.
    pub unheard: AtomicU64,
    /// Sum of capture-to-send latencies of the frames written since the last `take_latency`.
    latency_sum_us: AtomicU64,
    /// Frames in `latency_sum_us`.
    latency_count: AtomicU64,
    /// Largest latency since the last `take_latency`.
    latency_max_us: AtomicU64,
}

impl WriterCounters {
    /// Mean and largest capture-to-send latency in microseconds since the last call, and how
    /// many frames they cover; resets the window.
    pub fn take_latency(&self) -> (u64, u64, u64) {
        let sum = self.latency_sum_us.swap(0, Ordering::Relaxed);
        let n = self.latency_count.swap(0, Ordering::Relaxed);
        let max = self.latency_max_us.swap(0, Ordering::Relaxed);
        (sum.checked_div(n).unwrap_or(0), max, n)
    }
}

struct Slot {
    bytes: Vec<u8>,
    priority: Priority,
    captured: Instant,
}

struct Ring {
    slots: Vec<Slot>,
    head: usize,
    len: usize,
    closed: bool,
}

struct Shared {
    ring: Mutex<Ring>,
    ready: Condvar,
    counters: WriterCounters,
}

/// The writer: a queue of `capacity` slots of `slot_bytes` each and the thread that drains it.
pub struct Writer {
    shared: Arc<Shared>,
    slot_bytes: usize,
    thread: Option<JoinHandle<()>>,
}

fn lock(m: &Mutex<Ring>) -> MutexGuard<'_, Ring> {
    // A poisoned lock only means the other thread panicked mid-update of plain indices;
    // carrying on with them is safe.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

impl Writer {
    /// Starts the thread writing to `out`; all memory for the queue is allocated here.
    pub fn spawn(
        out: Box<dyn Write + Send>,
        capacity: usize,
        slot_bytes: usize,
    ) -> std::io::Result<Writer> {
        let capacity = capacity.max(2);
        let now = Instant::now();
        let slots = (0..capacity)
            .map(|_| Slot {
                bytes: Vec::with_capacity(slot_bytes),
                priority: Priority::Droppable,
                captured: now,
            })
            .collect();
        let shared = Arc::new(Shared {
            ring: Mutex::new(Ring {
                slots,
                head: 0,
                len: 0,
                closed: false,
            }),
            ready: Condvar::new(),
            counters: WriterCounters::default(),
        });
        let s = Arc::clone(&shared);
        // The thread's own start-up (its name, its thread-locals, its packet buffer)
        // allocates: spawning waits until that is done, so that none of it can land in the
        // frame loop on a loaded machine where the thread starts late.
        let started = Arc::new(std::sync::Barrier::new(2));
        let go = Arc::clone(&started);
        let thread = std::thread::Builder::new()
            .name("traxbox-writer".into())
            .spawn(move || {
                let local = Vec::with_capacity(slot_bytes);
                go.wait();
                drain(s, out, local)
            })?;
        started.wait();
        Ok(Writer {
            shared,
            slot_bytes,
            thread: Some(thread),
        })
    }

    /// Queues a copy of `packet`; never blocks on the sink and never allocates.
    /// `captured` is when its camera frame arrived, for the latency figure.
    pub fn push(&self, packet: &[u8], priority: Priority, captured: Instant) -> Pushed {
        if packet.len() > self.slot_bytes {
            return Pushed::Rejected;
        }
        let mut ring = lock(&self.shared.ring);
        let cap = ring.slots.len();
        let mut outcome = Pushed::Queued;
        if ring.len == cap {
            // Find the oldest preview packet, else the oldest droppable one, and close the
            // gap it leaves. A preview packet never pushes a Frame out.
            let oldest = |p: Priority| {
                (0..ring.len).find(|&k| ring.slots[(ring.head + k) % cap].priority == p)
            };
            let victim = match priority {
                Priority::Preview => oldest(Priority::Preview),
                _ => oldest(Priority::Preview).or_else(|| oldest(Priority::Droppable)),
            };
            let Some(k) = victim else {
                match priority {
                    Priority::Droppable => {
                        self.shared.counters.dropped.fetch_add(1, Ordering::Relaxed);
                    }
                    Priority::Preview => {
                        self.shared
                            .counters
                            .previews_dropped
                            .fetch_add(1, Ordering::Relaxed);
                    }
                    Priority::Keep => {}
                }
                return Pushed::Rejected;
            };
            let victim_priority = ring.slots[(ring.head + k) % cap].priority;
            for j in (0..k).rev() {
                let a = (ring.head + j) % cap;
                let b = (ring.head + j + 1) % cap;
                ring.slots.swap(a, b);
            }
            ring.head = (ring.head + 1) % cap;
            ring.len -= 1;
            let counter = match victim_priority {
                Priority::Preview => &self.shared.counters.previews_dropped,
                _ => &self.shared.counters.dropped,
            };
            counter.fetch_add(1, Ordering::Relaxed);
            outcome = Pushed::DroppedOldest;
        }
        let tail = (ring.head + ring.len) % cap;
        let slot = &mut ring.slots[tail];
        slot.bytes.clear();
        slot.bytes.extend_from_slice(packet);
        slot.priority = priority;
        slot.captured = captured;
        ring.len += 1;
        drop(ring);
        self.shared.ready.notify_one();
        outcome
    }

    /// Packets waiting to be written.
    pub fn queued(&self) -> usize {
        lock(&self.shared.ring).len
    }

    /// The shared counters.
    pub fn counters(&self) -> &WriterCounters {
        &self.shared.counters
    }

    /// Writes what is queued (waiting at most `timeout`), stops the thread and returns the
    /// bytes and packets written in all.
    pub fn finish(mut self, timeout: Duration) -> (u64, u64) {
        let deadline = Instant::now() + timeout;
        while self.queued() > 0 && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(2));
        }
        self.close();
        let c = &self.shared.counters;
        (
            c.bytes.load(Ordering::Relaxed),
            c.packets.load(Ordering::Relaxed),
        )
    }

    fn close(&mut self) {
        {
            let mut ring = lock(&self.shared.ring);
            ring.closed = true;
        }
        self.shared.ready.notify_all();
        if let Some(t) = self.thread.take() {
            // A thread stuck in a blocking write (a full pty nobody reads) is left behind
            // rather than hanging shutdown.
            if t.is_finished() || self.queued() == 0 {
                let _ = t.join();
            }
        }
    }
}

impl Drop for Writer {
    fn drop(&mut self) {
        self.close();
    }
}

/// The writer thread's loop; `local` is its packet buffer, as large as a queue slot.
fn drain(shared: Arc<Shared>, mut out: Box<dyn Write + Send>, mut local: Vec<u8>) {
    let mut failing = false;
    loop {
        let (priority, captured) = {
            let mut ring = lock(&shared.ring);
            while ring.len == 0 && !ring.closed {
                ring = shared.ready.wait(ring).unwrap_or_else(|p| p.into_inner());
            }
            if ring.len == 0 {
                break;
            }
            let head = ring.head;
            let cap = ring.slots.len();
            std::mem::swap(&mut local, &mut ring.slots[head].bytes);
            let meta = (ring.slots[head].priority, ring.slots[head].captured);
            ring.head = (head + 1) % cap;
            ring.len -= 1;
            meta
        };
        let c = &shared.counters;
        match out.write_all(&local).and_then(|_| out.flush()) {
            Ok(()) => {
                if failing {
                    crate::info!("link accepts packets again");
                    failing = false;
                }
                c.bytes.fetch_add(local.len() as u64, Ordering::Relaxed);
                c.packets.fetch_add(1, Ordering::Relaxed);
                if priority == Priority::Droppable {
                    let us = captured.elapsed().as_micros() as u64;
                    c.latency_sum_us.fetch_add(us, Ordering::Relaxed);
                    c.latency_count.fetch_add(1, Ordering::Relaxed);
                    c.latency_max_us.fetch_max(us, Ordering::Relaxed);
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotConnected => {
                // No host to hear it (the TCP sink says when one comes or goes).
                c.unheard.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                c.write_errors.fetch_add(1, Ordering::Relaxed);
                if !failing {
                    crate::warn!(
                        "link write failed: {e}; dropping packets until it recovers (is the host connected?)"
                    );
                    failing = true;
                }
                // A USB gadget without a host fails at once; do not spin on it.
                std::thread::sleep(Duration::from_millis(50));
            }
        }
    }
    let _ = out.flush();
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io;

    /// A sink that takes `delay` per write and records what it got.
    struct Slow {
        delay: Duration,
        got: Arc<Mutex<Vec<u8>>>,
    }

    impl Write for Slow {
        fn write(&mut self, b: &[u8]) -> io::Result<usize> {
            std::thread::sleep(self.delay);
            self.got.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn slow_link_drops_oldest_frames_and_keeps_the_rest() {
        let got = Arc::new(Mutex::new(Vec::new()));
        let w = Writer::spawn(
            Box::new(Slow {
                delay: Duration::from_millis(20),
                got: Arc::clone(&got),
            }),
            4,
            8,
        )
        .unwrap();
        let now = Instant::now();
        w.push(b"H", Priority::Keep, now);
        let started = Instant::now();
        for i in 0..40u8 {
            w.push(&[b'a' + (i % 26)], Priority::Droppable, now);
        }
        // 40 pushes against a 20 ms sink: capture must not have waited for it.
        assert!(
            started.elapsed() < Duration::from_millis(15),
            "{:?}",
            started.elapsed()
        );
        let dropped = w.counters().dropped.load(Ordering::Relaxed);
        let (total, _) = w.finish(Duration::from_secs(2));
        let got = got.lock().unwrap().clone();
        assert_eq!(got[0], b'H', "Hello kept: {got:?}");
        assert_eq!(total as usize, got.len());
        assert_eq!(got.len() as u64 + dropped, 41);
        // The newest frame always reaches the link.
        assert_eq!(*got.last().unwrap(), b'a' + (39 % 26));
        assert!(dropped >= 35, "dropped {dropped}");
    }

    #[test]
    fn kept_packets_are_not_dropped_and_oversize_is_rejected() {
        let got = Arc::new(Mutex::new(Vec::new()));
        let w = Writer::spawn(
            Box::new(Slow {
                delay: Duration::from_millis(30),
                got: Arc::clone(&got),
            }),
            2,
            4,
        )
        .unwrap();
        let now = Instant::now();
        assert_eq!(w.push(b"toolong", Priority::Keep, now), Pushed::Rejected);
        for _ in 0..5 {
            w.push(b"K", Priority::Keep, now);
        }
        assert_eq!(w.push(b"f", Priority::Droppable, now), Pushed::Rejected);
        w.finish(Duration::from_secs(2));
        let got = got.lock().unwrap().clone();
        assert!(got.iter().all(|&b| b == b'K'), "{got:?}");
    }
    #[test]
    fn preview_packets_give_way_before_frames_and_never_push_a_frame_out() {
        let got = Arc::new(Mutex::new(Vec::new()));
        let w = Writer::spawn(
            Box::new(Slow {
                delay: Duration::from_millis(200),
                got: Arc::clone(&got),
            }),
            3,
            4,
        )
        .unwrap();
        let now = Instant::now();
        // The thread takes the first packet and sits in its 200 ms write.
        w.push(b"0", Priority::Keep, now);
        std::thread::sleep(Duration::from_millis(50));
        w.push(b"f", Priority::Droppable, now);
        w.push(b"p", Priority::Preview, now);
        w.push(b"q", Priority::Preview, now);
        // Full: a Frame pushes the oldest preview packet out, not the older Frame.
        assert_eq!(
            w.push(b"g", Priority::Droppable, now),
            Pushed::DroppedOldest
        );
        // Full of one Frame, one preview and one Frame: a preview packet replaces a preview.
        assert_eq!(w.push(b"r", Priority::Preview, now), Pushed::DroppedOldest);
        w.push(b"h", Priority::Droppable, now);
        // Now Frames only: a preview packet is refused (and counted as lost).
        assert_eq!(w.push(b"s", Priority::Preview, now), Pushed::Rejected);
        let c = w.counters();
        assert_eq!(c.previews_dropped.load(Ordering::Relaxed), 4);
        assert_eq!(c.dropped.load(Ordering::Relaxed), 0);
        w.finish(Duration::from_secs(3));
        assert_eq!(got.lock().unwrap().as_slice(), b"0fgh");
    }
}
