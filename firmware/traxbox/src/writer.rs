//! The sending thread: packets in through a bounded queue, bytes out to the sink.
//!
//! Capture must never wait for a slow link, so [`Writer::push`] only copies the packet into a
//! slot allocated at start-up and returns. When every slot is taken, the oldest preview packet
//! gives way first, then the oldest droppable packet (a Frame), and each is counted; Hello,
//! Board, Stats and Log are kept. A preview that loses a packet is of no use to the host (its
//! later chunks cannot be decoded and its Setup would describe an image the host does not
//! have), so every other queued packet of that preview goes with it and [`Pushed`] names the
//! preview, for the sender to abandon it. The thread swaps the slot's buffer with its own
//! before writing, so neither side allocates per packet.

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
    /// A chunk or the Setup of preview `id`: the first to go when the queue is full (Frames
    /// go first), taking the rest of its preview with it.
    Preview(u8),
}

/// What happened to a pushed packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pushed {
    /// Queued with room to spare.
    Queued,
    /// Queued; the oldest Frame was dropped to make room.
    DroppedFrame,
    /// Preview `id` lost its oldest queued packet to make room, and every other queued packet
    /// of it went too: the sender must abandon that preview (send no more of it, no Setup).
    /// The pushed packet was queued unless it belonged to that preview.
    DroppedPreview(u8),
    /// Not queued: the queue held only packets that must be kept (or, for a preview packet,
    /// only Frames and kept packets), or it is larger than a slot. A refused preview packet
    /// loses its preview as [`Pushed::DroppedPreview`] does.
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
    /// Preview packets (chunks and Setups) dropped from the queue or refused by it, each
    /// losing its preview (with the rest of that preview's queued packets, counted too).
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

impl Ring {
    /// Removes every queued packet of preview `id`, keeping the others in order (slots are
    /// swapped, never freed); returns how many went.
    fn remove_preview(&mut self, id: u8) -> u64 {
        let cap = self.slots.len();
        let mut kept = 0;
        for k in 0..self.len {
            if self.slots[(self.head + k) % cap].priority != Priority::Preview(id) {
                self.slots
                    .swap((self.head + kept) % cap, (self.head + k) % cap);
                kept += 1;
            }
        }
        let removed = self.len - kept;
        self.len = kept;
        removed as u64
    }

    /// Removes the oldest Frame (there is one), keeping the others in order.
    fn remove_oldest_frame(&mut self) {
        let cap = self.slots.len();
        let Some(k) = (0..self.len)
            .find(|&k| self.slots[(self.head + k) % cap].priority == Priority::Droppable)
        else {
            return;
        };
        // Shift the packets before it up by one and let the head pass over the gap.
        for j in (0..k).rev() {
            self.slots
                .swap((self.head + j) % cap, (self.head + j + 1) % cap);
        }
        self.head = (self.head + 1) % cap;
        self.len -= 1;
    }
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
        let c = &self.shared.counters;
        if packet.len() > self.slot_bytes {
            if matches!(priority, Priority::Preview(_)) {
                c.previews_dropped.fetch_add(1, Ordering::Relaxed);
            }
            return Pushed::Rejected;
        }
        let mut ring = lock(&self.shared.ring);
        let cap = ring.slots.len();
        let mut outcome = Pushed::Queued;
        if ring.len == cap {
            // The oldest preview packet, else (for a packet other than a preview's) the oldest
            // Frame. A preview packet never pushes a Frame out.
            let oldest = |want: fn(Priority) -> bool| {
                (0..ring.len)
                    .map(|k| ring.slots[(ring.head + k) % cap].priority)
                    .find(|&p| want(p))
            };
            let preview = oldest(|p| matches!(p, Priority::Preview(_)));
            match (preview, priority) {
                (Some(Priority::Preview(id)), _) => {
                    let n = ring.remove_preview(id);
                    c.previews_dropped.fetch_add(n, Ordering::Relaxed);
                    if priority == Priority::Preview(id) {
                        // An earlier packet of this very preview is gone: this one is useless.
                        c.previews_dropped.fetch_add(1, Ordering::Relaxed);
                        return Pushed::DroppedPreview(id);
                    }
                    outcome = Pushed::DroppedPreview(id);
                }
                (_, Priority::Preview(_)) => {
                    c.previews_dropped.fetch_add(1, Ordering::Relaxed);
                    return Pushed::Rejected;
                }
                _ => {
                    if oldest(|p| p == Priority::Droppable).is_none() {
                        if priority == Priority::Droppable {
                            c.dropped.fetch_add(1, Ordering::Relaxed);
                        }
                        return Pushed::Rejected;
                    }
                    ring.remove_oldest_frame();
                    c.dropped.fetch_add(1, Ordering::Relaxed);
                    outcome = Pushed::DroppedFrame;
                }
            }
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
        w.push(b"p", Priority::Preview(1), now);
        w.push(b"q", Priority::Preview(2), now);
        // Full: a Frame pushes the oldest preview packet out, not the older Frame.
        assert_eq!(
            w.push(b"g", Priority::Droppable, now),
            Pushed::DroppedPreview(1)
        );
        // Full of one Frame, preview 2 and one Frame: preview 3's packet replaces preview 2's.
        assert_eq!(
            w.push(b"r", Priority::Preview(3), now),
            Pushed::DroppedPreview(2)
        );
        assert_eq!(
            w.push(b"h", Priority::Droppable, now),
            Pushed::DroppedPreview(3)
        );
        // Now Frames only: a preview packet is refused (and counted as lost).
        assert_eq!(w.push(b"s", Priority::Preview(4), now), Pushed::Rejected);
        let c = w.counters();
        assert_eq!(c.previews_dropped.load(Ordering::Relaxed), 4);
        assert_eq!(c.dropped.load(Ordering::Relaxed), 0);
        w.finish(Duration::from_secs(3));
        assert_eq!(got.lock().unwrap().as_slice(), b"0fgh");
    }

    #[test]
    fn a_dropped_preview_packet_takes_the_rest_of_its_preview_along() {
        let got = Arc::new(Mutex::new(Vec::new()));
        let w = Writer::spawn(
            Box::new(Slow {
                delay: Duration::from_millis(200),
                got: Arc::clone(&got),
            }),
            4,
            4,
        )
        .unwrap();
        let now = Instant::now();
        w.push(b"0", Priority::Keep, now);
        std::thread::sleep(Duration::from_millis(50));
        w.push(b"a", Priority::Preview(1), now);
        w.push(b"b", Priority::Preview(1), now);
        w.push(b"f", Priority::Droppable, now);
        w.push(b"c", Priority::Preview(2), now);
        // Full: a kept packet drops preview 1's oldest packet, and its other one goes too.
        assert_eq!(w.push(b"K", Priority::Keep, now), Pushed::DroppedPreview(1));
        assert_eq!(w.queued(), 3, "f, c, K");
        assert_eq!(w.push(b"d", Priority::Preview(2), now), Pushed::Queued);
        // Full again: preview 2's next packet finds its own oldest packet the victim, so
        // preview 2 goes whole and the new packet is refused with it.
        assert_eq!(
            w.push(b"e", Priority::Preview(2), now),
            Pushed::DroppedPreview(2)
        );
        assert_eq!(w.queued(), 2, "f, K");
        let c = w.counters();
        assert_eq!(c.previews_dropped.load(Ordering::Relaxed), 5);
        assert_eq!(c.dropped.load(Ordering::Relaxed), 0);
        w.finish(Duration::from_secs(3));
        assert_eq!(got.lock().unwrap().as_slice(), b"0fK");
    }
}
