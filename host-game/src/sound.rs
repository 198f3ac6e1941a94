//! Event sounds: synthesized tones for the game's events, played without blocking.
//!
//! The pure part is always compiled and testable without an audio device: [`cue_for`] maps a
//! game [`Event`] to a [`Cue`], and [`synth`] renders a cue as mono `f32` samples (no asset
//! files). [`Sound`] plays them: with the cargo feature `sound` it opens the default output
//! through rodio; without the feature, with `--mute`, or when no output device opens, it is
//! silent and says why once on stderr.

use crate::game::{Event, PieceId};

/// A short sound for one kind of event.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cue {
    /// Two connectors joined: a short high click.
    Joined,
    /// The train left the station: a two-note whistle, low then high.
    Departure,
    /// The train crossed a piece: a rising chirp, higher and longer for more points.
    Score {
        /// Points for the piece (the chirp stops growing at [`SCORE_POINTS_MAX`]).
        points: u32,
    },
    /// The game ended: a long falling tone.
    GameOver,
    /// One second of the start-tag hold has passed, or of the time left to put the train's
    /// track down: a countdown beep.
    Countdown,
    /// Two joined tracks came apart: a low double knock, unlike the join click.
    Unjoined,
}

/// Points at and above which the score chirp reaches its top pitch and length.
pub const SCORE_POINTS_MAX: u32 = 500;

/// Peak amplitude of every cue: leaves headroom when a few cues overlap in the mixer.
const PEAK: f32 = 0.45;
/// Raised-cosine fade in and out, so a cue starts and ends at zero (no click at the edges).
const FADE_IN_S: f32 = 0.008;
const FADE_OUT_S: f32 = 0.015;

/// The cue for an event, or `None` for events that make no sound.
pub fn cue_for(event: &Event) -> Option<Cue> {
    match *event {
        Event::Joined { .. } => Some(Cue::Joined),
        Event::Departure => Some(Cue::Departure),
        Event::Score { points, .. } => Some(Cue::Score { points }),
        Event::GameOver { .. } => Some(Cue::GameOver),
        Event::StartProgress { .. } | Event::CarryCountdown { .. } => Some(Cue::Countdown),
        // The station's join goes on purpose when the station is removed: no alarm for it.
        Event::Unjoined { a, b } if a.piece != PieceId::Station && b.piece != PieceId::Station => {
            Some(Cue::Unjoined)
        }
        _ => None,
    }
}

impl Cue {
    /// Length of the cue in seconds; [`synth`] returns `round(duration_s * rate)` samples.
    pub fn duration_s(self) -> f32 {
        match self {
            Cue::Joined => 0.04,
            Cue::Departure => 0.45,
            Cue::Score { points } => 0.12 + 0.18 * score_fraction(points),
            Cue::GameOver => 0.9,
            Cue::Countdown => 0.08,
            Cue::Unjoined => 0.16,
        }
    }

    /// Instantaneous frequency (Hz) at `t` seconds into the cue.
    fn frequency_hz(self, t: f32) -> f32 {
        let d = self.duration_s();
        match self {
            Cue::Joined => 1800.0,
            // Two notes a fourth apart (E5 then A5), like a guard's whistle.
            Cue::Departure => {
                if t < d * 0.4 {
                    660.0
                } else {
                    880.0
                }
            }
            Cue::Score { points } => {
                let top = 900.0 + 900.0 * score_fraction(points);
                800.0 + (top - 800.0) * (t / d)
            }
            // Two octaves down, exponentially, so the fall sounds even to the ear.
            Cue::GameOver => 660.0 * 0.25f32.powf(t / d),
            // Low, so it is not mistaken for a join click.
            Cue::Countdown => 440.0,
            // Low and falling a little: something came apart.
            Cue::Unjoined => 220.0 - 60.0 * (t / d),
        }
    }

    /// Amplitude envelope (0..=1) at `t` seconds, before the edge fades.
    fn shape(self, t: f32) -> f32 {
        let d = self.duration_s();
        match self {
            // A click dies away fast.
            Cue::Joined => (-t / 0.012).exp(),
            // A short dip between the two whistle notes keeps them apart.
            Cue::Departure => {
                let split = d * 0.4;
                let dip = ((t - split).abs() / 0.012).min(1.0);
                0.2 + 0.8 * dip
            }
            Cue::GameOver => 1.0 - 0.5 * (t / d),
            // Two knocks: each dies away fast, the second starts halfway.
            Cue::Unjoined => {
                let half = d / 2.0;
                (-(t % half) / 0.02).exp()
            }
            Cue::Score { .. } | Cue::Countdown => 1.0,
        }
    }
}

/// 0..=1: how far `points` is toward [`SCORE_POINTS_MAX`].
fn score_fraction(points: u32) -> f32 {
    points.min(SCORE_POINTS_MAX) as f32 / SCORE_POINTS_MAX as f32
}

/// Raised-cosine ramp: 0 at `x <= 0`, 1 at `x >= 1`.
fn ramp(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    0.5 - 0.5 * (std::f32::consts::PI * x).cos()
}

/// Renders `cue` as mono samples at `sample_rate` Hz, each within [-1, 1], starting and
/// ending at zero. A `sample_rate` of 0 gives no samples.
pub fn synth(cue: Cue, sample_rate: u32) -> Vec<f32> {
    if sample_rate == 0 {
        return Vec::new();
    }
    let rate = sample_rate as f32;
    let d = cue.duration_s();
    let n = (d * rate).round() as usize;
    let mut out = Vec::with_capacity(n);
    // Phase is accumulated (not f*t) so the sweeps and note changes stay continuous.
    let mut phase = 0.0f32;
    let step = std::f32::consts::TAU / rate;
    for i in 0..n {
        let t = i as f32 / rate;
        let left = (n - 1 - i) as f32 / rate;
        let edge = ramp(t / FADE_IN_S) * ramp(left / FADE_OUT_S);
        out.push((PEAK * cue.shape(t) * edge * phase.sin()).clamp(-1.0, 1.0));
        phase = (phase + step * cue.frequency_hz(t)) % std::f32::consts::TAU;
    }
    out
}

/// Plays cues for game events, or stays silent.
pub struct Sound {
    #[cfg(feature = "sound")]
    out: Option<rodio::MixerDeviceSink>,
    /// Sample rate cues are rendered at (the device's, so the mixer need not resample).
    rate: u32,
    /// Cues handed to the output so far.
    played: u64,
}

impl std::fmt::Debug for Sound {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sound")
            .field("active", &self.is_active())
            .field("rate", &self.rate)
            .field("played", &self.played)
            .finish()
    }
}

impl Sound {
    /// Opens the default audio output when `enabled` and the `sound` feature is built in;
    /// otherwise, or when no device opens, a silent `Sound`. Never panics; prints one line
    /// on stderr saying why it is silent (nothing when `enabled` is false: the user asked).
    pub fn open(enabled: bool) -> Sound {
        if !enabled {
            return Sound::silent();
        }
        Sound::open_output()
    }

    /// A `Sound` that plays nothing.
    pub fn silent() -> Sound {
        Sound {
            #[cfg(feature = "sound")]
            out: None,
            rate: 48_000,
            played: 0,
        }
    }

    #[cfg(not(feature = "sound"))]
    fn open_output() -> Sound {
        eprintln!("trax-game: sound off: this build has no sound (rebuild with `--features sound`, which needs libasound2-dev)");
        Sound::silent()
    }

    #[cfg(feature = "sound")]
    fn open_output() -> Sound {
        match rodio::DeviceSinkBuilder::open_default_sink() {
            Ok(mut sink) => {
                // Dropping the sink at exit is expected: no farewell message on stderr.
                sink.log_on_drop(false);
                let rate = sink.config().sample_rate().get();
                eprintln!("trax-game: sound on ({rate} Hz); --mute turns it off");
                Sound {
                    out: Some(sink),
                    rate,
                    played: 0,
                }
            }
            Err(e) => {
                eprintln!("trax-game: sound off: no audio output could be opened ({e}); the game runs silent");
                Sound::silent()
            }
        }
    }

    /// Whether cues actually reach an audio device.
    pub fn is_active(&self) -> bool {
        #[cfg(feature = "sound")]
        {
            self.out.is_some()
        }
        #[cfg(not(feature = "sound"))]
        {
            false
        }
    }

    /// Cues handed to the audio device so far (0 while silent).
    pub fn played(&self) -> u64 {
        self.played
    }

    /// Starts the cues for `events` (one tick's worth) and returns at once: the samples go to
    /// the output's mixer, which plays them on its own thread. Within one call each kind of
    /// cue sounds at most once (five joins in a tick are one click, not a loud stack);
    /// of several scores the highest plays.
    pub fn play(&mut self, events: &[Event]) {
        if !self.is_active() {
            return;
        }
        let mut cues: Vec<Cue> = Vec::new();
        for cue in events.iter().filter_map(cue_for) {
            let same = cues
                .iter_mut()
                .find(|c| std::mem::discriminant(*c) == std::mem::discriminant(&cue));
            match (same, cue) {
                (Some(Cue::Score { points: kept }), Cue::Score { points }) => {
                    *kept = (*kept).max(points);
                }
                (Some(_), _) => {}
                (None, _) => cues.push(cue),
            }
        }
        for cue in cues {
            self.start(cue);
        }
    }

    #[cfg(feature = "sound")]
    fn start(&mut self, cue: Cue) {
        let (Some(out), Some(rate)) = (&self.out, std::num::NonZero::new(self.rate)) else {
            return;
        };
        let samples = synth(cue, self.rate);
        let one = std::num::NonZero::<u16>::MIN;
        // Mixer::add only queues the source on a channel: it does not wait for the device.
        out.mixer()
            .add(rodio::buffer::SamplesBuffer::new(one, rate, samples));
        self.played += 1;
    }

    #[cfg(not(feature = "sound"))]
    fn start(&mut self, _cue: Cue) {}
}
