//! Event sounds without an audio device: event -> cue mapping, synthesized waveforms and the
//! silent fallback.

use host_game::game::{ConnectorRef, EndCause, Ending, Event, PieceId, TrackKind, Vec2};
use host_game::sound::{cue_for, synth, Cue, Sound, SCORE_POINTS_MAX};

const RATE: u32 = 48_000;

fn joined() -> Event {
    Event::Joined {
        a: ConnectorRef {
            piece: PieceId::Station,
            edge: 0,
        },
        b: ConnectorRef {
            piece: PieceId::Station,
            edge: 2,
        },
    }
}

fn score(points: u32) -> Event {
    Event::Score {
        points,
        piece: TrackKind::Turn,
        id: PieceId::Station,
        total: points + 300,
    }
}

fn game_over() -> Event {
    Event::GameOver {
        ending: Ending {
            cause: EndCause::NoTrackAhead,
            score: 1200,
            time_s: 42.0,
            train_pos: Vec2 { x: 100.0, y: 50.0 },
            pieces_crossed: 7,
        },
    }
}

fn all_cues() -> Vec<Cue> {
    vec![
        Cue::Joined,
        Cue::Departure,
        Cue::Score { points: 50 },
        Cue::Score { points: 500 },
        Cue::GameOver,
        Cue::Countdown,
        Cue::Unjoined,
    ]
}

fn rms(s: &[f32]) -> f32 {
    (s.iter().map(|x| x * x).sum::<f32>() / s.len().max(1) as f32).sqrt()
}

/// Dominant frequency of a (mostly) pure tone by zero crossings: two per period.
fn zc_hz(s: &[f32], rate: u32) -> f32 {
    let crossings = s
        .windows(2)
        .filter(|w| (w[0] < 0.0) != (w[1] < 0.0))
        .count();
    crossings as f32 / 2.0 / (s.len() as f32 / rate as f32)
}

#[test]
fn events_map_to_their_cues() {
    assert_eq!(cue_for(&joined()), Some(Cue::Joined));
    assert_eq!(cue_for(&Event::Departure), Some(Cue::Departure));
    assert_eq!(cue_for(&score(200)), Some(Cue::Score { points: 200 }));
    assert_eq!(cue_for(&game_over()), Some(Cue::GameOver));
    assert_eq!(
        cue_for(&Event::StartProgress { remaining_s: 2 }),
        Some(Cue::Countdown)
    );
    // Events that are shown but not heard.
    for e in [
        Event::GameStarted,
        Event::StartCancelled,
        Event::FirstTrack,
        Event::StationGone,
        Event::TrainLifted,
        Event::TrainSetDown,
        Event::BoardFound { cols: 6, rows: 4 },
    ] {
        assert_eq!(cue_for(&e), None, "{e:?}");
    }
}

#[test]
fn lengths_follow_the_durations() {
    for rate in [22_050, 44_100, 48_000] {
        for cue in all_cues() {
            let s = synth(cue, rate);
            let want = (cue.duration_s() * rate as f32).round() as usize;
            assert_eq!(s.len(), want, "{cue:?} at {rate} Hz");
        }
    }
    assert_eq!(synth(Cue::Joined, RATE).len(), 1920); // 40 ms
    assert_eq!(synth(Cue::Departure, RATE).len(), 21_600); // 450 ms
    assert_eq!(synth(Cue::GameOver, RATE).len(), 43_200); // 900 ms
    assert_eq!(synth(Cue::Score { points: 0 }, RATE).len(), 5760); // 120 ms
    assert_eq!(synth(Cue::Score { points: 500 }, RATE).len(), 14_400); // 300 ms
                                                                       // Past the cap the chirp stops growing.
    assert_eq!(
        synth(Cue::Score { points: 5000 }, RATE),
        synth(
            Cue::Score {
                points: SCORE_POINTS_MAX
            },
            RATE
        )
    );
    assert!(synth(Cue::Joined, 0).is_empty());
}

#[test]
fn cues_are_audible_bounded_and_click_free() {
    let ms = (RATE / 1000) as usize;
    for cue in all_cues() {
        let s = synth(cue, RATE);
        let r = rms(&s);
        assert!(r > 0.05, "{cue:?} too quiet: rms {r}");
        let peak = s.iter().fold(0.0f32, |m, x| m.max(x.abs()));
        assert!(peak <= 1.0 && peak > 0.2, "{cue:?} peak {peak}");
        assert!(s.iter().all(|x| x.is_finite()));
        let head = s[..ms].iter().fold(0.0f32, |m, x| m.max(x.abs()));
        let tail = s[s.len() - ms..].iter().fold(0.0f32, |m, x| m.max(x.abs()));
        assert!(head < 0.05, "{cue:?} starts with a click: {head}");
        assert!(tail < 0.05, "{cue:?} ends with a click: {tail}");
    }
}

#[test]
fn cues_have_their_pitches() {
    let near = |got: f32, want: f32, what: &str| {
        assert!(
            (got - want).abs() < want * 0.05,
            "{what}: {got:.0} Hz, want {want:.0}"
        )
    };
    near(zc_hz(&synth(Cue::Joined, RATE), RATE), 1800.0, "click");
    near(
        zc_hz(&synth(Cue::Countdown, RATE), RATE),
        440.0,
        "countdown",
    );
    // Whistle: the low note over the first 40 %, the high one after.
    let w = synth(Cue::Departure, RATE);
    let split = w.len() * 2 / 5;
    near(zc_hz(&w[..split], RATE), 660.0, "whistle low");
    near(zc_hz(&w[split..], RATE), 880.0, "whistle high");
    // Chirp rises from 800 Hz and ends higher for more points.
    let quarter = |s: &[f32], k: usize| {
        let q = s.len() / 4;
        zc_hz(&s[k * q..(k + 1) * q], RATE)
    };
    let small = synth(Cue::Score { points: 50 }, RATE);
    let big = synth(Cue::Score { points: 500 }, RATE);
    assert!(quarter(&small, 3) > quarter(&small, 0) * 1.1);
    assert!(quarter(&big, 3) > quarter(&big, 0) * 1.5);
    assert!(quarter(&big, 3) > quarter(&small, 3) * 1.5);
    // Game over falls two octaves: each quarter lower than the one before.
    let g = synth(Cue::GameOver, RATE);
    let qs: Vec<f32> = (0..4).map(|k| quarter(&g, k)).collect();
    assert!(qs.windows(2).all(|p| p[1] < p[0] * 0.8), "{qs:?}");
    near(
        qs[0],
        660.0 * 0.25f32.powf(0.125),
        "game over first quarter",
    );
}

#[test]
fn different_cues_sound_different() {
    let cues = [
        Cue::Joined,
        Cue::Departure,
        Cue::Score { points: 200 },
        Cue::GameOver,
        Cue::Countdown,
    ];
    let sig: Vec<(usize, f32)> = cues
        .iter()
        .map(|&c| {
            let s = synth(c, RATE);
            (s.len(), zc_hz(&s, RATE))
        })
        .collect();
    for i in 0..sig.len() {
        for j in i + 1..sig.len() {
            let (li, fi) = sig[i];
            let (lj, fj) = sig[j];
            let differ = li != lj || (fi - fj).abs() > 0.1 * fi.max(fj);
            assert!(
                differ,
                "{:?} and {:?} alike: {:?} {:?}",
                cues[i], cues[j], sig[i], sig[j]
            );
            // Pitch alone tells them apart, too (the length may be masked by others).
            assert!(
                (fi - fj).abs() > 30.0,
                "{:?} {fi:.0} Hz vs {:?} {fj:.0} Hz",
                cues[i],
                cues[j]
            );
        }
    }
}

#[test]
fn muted_or_deviceless_sound_is_silent_and_never_panics() {
    let events = [
        joined(),
        joined(),
        Event::Departure,
        score(100),
        score(500),
        game_over(),
        Event::StartProgress { remaining_s: 1 },
        Event::GameStarted,
    ];
    let mut muted = Sound::open(false);
    assert!(!muted.is_active());
    muted.play(&events);
    muted.play(&[]);
    assert_eq!(muted.played(), 0);

    // Without the feature there is no output; with it, whatever this machine has (a CI box
    // has no sound card): either way play returns and counts only what reached a device.
    let mut asked = Sound::open(true);
    if cfg!(not(feature = "sound")) {
        assert!(!asked.is_active());
    }
    let t0 = std::time::Instant::now();
    for _ in 0..100 {
        asked.play(&events);
    }
    assert!(
        t0.elapsed().as_millis() < 500,
        "play blocked: {:?}",
        t0.elapsed()
    );
    if asked.is_active() {
        // Two joins are one click; two scores one chirp: 5 cues per call.
        assert_eq!(asked.played(), 500);
    } else {
        assert_eq!(asked.played(), 0);
    }
}
