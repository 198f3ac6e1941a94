//! Per-frame statistics: processing time, frame rate, drops and latency, per report window.
//!
//! Plain counters updated in place, so keeping statistics allocates nothing per frame.

use std::time::Duration;

/// Processing-time figures over a set of frames, in microseconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Timing {
    /// Frames counted.
    pub frames: u64,
    /// Sum of processing times.
    pub sum_us: u64,
    /// Shortest processing time (0 when no frame).
    pub min_us: u64,
    /// Longest processing time.
    pub max_us: u64,
}

impl Timing {
    /// Adds one frame's processing time.
    pub fn add(&mut self, d: Duration) {
        let us = d.as_micros() as u64;
        self.min_us = if self.frames == 0 {
            us
        } else {
            self.min_us.min(us)
        };
        self.max_us = self.max_us.max(us);
        self.sum_us += us;
        self.frames += 1;
    }

    /// Mean processing time (0 when no frame).
    pub fn mean_us(&self) -> u64 {
        self.sum_us.checked_div(self.frames).unwrap_or(0)
    }
}

/// How often each tracker limit was hit since start: what may be missing from the stream.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LimitCounts {
    /// Frames in which the detector reached its tags-per-frame limit.
    pub tags: u64,
    /// Frames in which the contour store was full.
    pub contours: u64,
    /// Frames in which the contour point arena was full.
    pub points: u64,
    /// Tag detections no track took because every track slot was in use.
    pub untracked: u64,
    /// Tracked tags left out of Frame messages (more than a Frame holds).
    pub unsent: u64,
    /// Frames in which a stage stopped on its share of the frame budget
    /// (`trax_tracker::budget`): first-pass decodes, second-chance windows, reads through a
    /// cover (bitten borders and interiors), known-track searches.
    pub budget: [u64; 4],
}

impl LimitCounts {
    /// Adds one frame's limit report and the number of its tracked tags not sent.
    pub fn add(&mut self, limits: &trax_tracker::pipeline::FrameLimits, unsent: usize) {
        self.tags += limits.detector.tags as u64;
        self.contours += limits.detector.contours as u64;
        self.points += limits.detector.contour_points as u64;
        self.untracked += limits.untracked as u64;
        self.unsent += unsent as u64;
        let b = limits.budget;
        for (n, hit) in self.budget.iter_mut().zip([
            b.decodes,
            b.windows,
            b.partial_reads || b.interiors,
            b.known_searches,
        ]) {
            *n += hit as u64;
        }
    }
}

/// Totals of one run, returned when it ends.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Summary {
    /// Frames the tracker processed.
    pub frames: u64,
    /// Processing time over all frames.
    pub timing: Timing,
    /// Frames dropped because the link was slower than the camera.
    pub dropped: u64,
    /// Frames the source skipped (incomplete buffers) or lost (sequence gaps).
    pub skipped: u64,
    /// Bytes written to the sink.
    pub bytes: u64,
    /// Packets written to the sink.
    pub packets: u64,
    /// Mean capture-to-send latency over the run, microseconds.
    pub latency_mean_us: u64,
    /// Largest capture-to-send latency over the run, microseconds.
    pub latency_max_us: u64,
    /// Host packets rejected (bad CRC, framing, version).
    pub link_errors: u64,
    /// Tracker limits hit over the run.
    pub limits: LimitCounts,
    /// Preview packets the writer dropped because its queue was full.
    pub previews_dropped: u64,
    /// Previews abandoned because one of their packets was dropped (no Setup sent for them).
    pub previews_abandoned: u64,
    /// Wall time of the run in seconds.
    pub seconds: f64,
}

impl Summary {
    /// Processed frames per second of wall time.
    pub fn fps(&self) -> f64 {
        if self.seconds > 0.0 {
            self.frames as f64 / self.seconds
        } else {
            0.0
        }
    }

    /// Tracker time as a percentage of one core at the measured frame rate.
    pub fn cpu_percent(&self) -> f64 {
        if self.seconds > 0.0 {
            self.timing.sum_us as f64 / 1e4 / self.seconds
        } else {
            0.0
        }
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} frames in {:.1} s ({:.1} fps); processing mean {} us, min {} us, max {} us ({:.1} % of a core); \
             latency mean {} us, max {} us; dropped {}, skipped {}; {} bytes in {} packets ({:.1} bytes/frame); link errors {}; \
             limits hit: tags {}, contours {}, points {} (frames), untracked {}, unsent {} (tags); \
             previews: {} packets dropped, {} abandoned (the link was full)",
            self.frames,
            self.seconds,
            self.fps(),
            self.timing.mean_us(),
            self.timing.min_us,
            self.timing.max_us,
            self.cpu_percent(),
            self.latency_mean_us,
            self.latency_max_us,
            self.dropped,
            self.skipped,
            self.bytes,
            self.packets,
            self.bytes as f64 / self.frames.max(1) as f64,
            self.link_errors,
            self.limits.tags,
            self.limits.contours,
            self.limits.points,
            self.limits.untracked,
            self.limits.unsent,
            self.previews_dropped,
            self.previews_abandoned
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timing_mean_min_max() {
        let mut t = Timing::default();
        assert_eq!(t.mean_us(), 0);
        for us in [300, 100, 200] {
            t.add(Duration::from_micros(us));
        }
        assert_eq!(
            (t.frames, t.mean_us(), t.min_us, t.max_us),
            (3, 200, 100, 300)
        );
    }

    #[test]
    fn cpu_percent_of_one_core() {
        let s = Summary {
            frames: 300,
            timing: Timing {
                frames: 300,
                sum_us: 500_000,
                min_us: 1,
                max_us: 2,
            },
            seconds: 10.0,
            ..Summary::default()
        };
        // 0.5 s of tracker time in 10 s of wall time = 5 %.
        assert!((s.cpu_percent() - 5.0).abs() < 1e-9);
        assert!((s.fps() - 30.0).abs() < 1e-9);
    }
}
