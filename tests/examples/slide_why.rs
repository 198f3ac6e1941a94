//! Why slid cards are not followed: every slide frame of the slide sequences in which a card
//! is not reported Seen at its place, tallied by what the box reported for it and by why the
//! known track's read fails even from the card's true outline.
//!
//! `cargo run --release -p trax-tests --example slide_why -- tuning|held_out N [--scenario NAME] [--seed S] [--verbose]`
//! runs sequences 0..N of the seed set (the same as `slide_eval`, docs/testing.md section 3)
//! through the tracker's pipeline as the daemon builds it, the lens known exactly. For each
//! card in each frame of its push it compares the pipeline's report with the truth in the
//! image (Seen within a tenth of a side of the true centre counts as seen) and, when the card
//! is not seen, reads it through `partial::read_why` from its true outline, as its known
//! track (`Expect::Known`). "truth reads" then means the failure is the search (the card is
//! not where the track predicts it), any other reason that even the true outline does not
//! read. `--verbose` prints one line per such frame. One thread; a tuning tool, for the
//! tuning set.

use std::collections::BTreeMap;
use trax_sim::{Scenario, SimSource};
use trax_tests::slides::{plan, SeedSet, FPS, SETTLE_S};
use trax_tracker::corners::Linear;
use trax_tracker::decode::{DecodeConfig, Frames};
use trax_tracker::source::FrameSource;
use trax_tracker::{partial, GrayView, TrackState};

fn centre(c: &[[f64; 2]; 4]) -> [f64; 2] {
    [
        (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4.0,
        (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4.0,
    ]
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: slide_why tuning|held_out N [--scenario NAME] [--seed S] [--verbose]";
    let (set, n) = SeedSet::from_args(&args, usage)?;
    let value = |flag: &str| {
        args.iter()
            .position(|a| a == flag)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let only = value("--scenario");
    if let Some(name) = &only {
        anyhow::ensure!(
            Scenario::ALL.iter().any(|s| s.name() == name),
            "unknown scenario {name:?}: one of indirect, dim, dark_background, direct_spot, half_shadow, gradient\n{usage}"
        );
    }
    let only_seed = match value("--seed") {
        Some(s) => Some(
            s.parse::<u64>()
                .map_err(|_| anyhow::anyhow!("--seed {s:?} is not a number\n{usage}"))?,
        ),
        None => None,
    };
    let verbose = args.iter().any(|a| a == "--verbose");
    let mut tally: BTreeMap<String, usize> = BTreeMap::new();
    for sc in Scenario::ALL {
        if only.as_deref().is_some_and(|o| o != sc.name()) {
            continue;
        }
        for k in 0..n {
            let seed = set.seed(sc, k);
            if only_seed.is_some_and(|s| s != seed) {
                continue;
            }
            let Some(p) = plan(seed, sc) else { continue };
            let mut profile = board_config::Profile::default();
            trax_tests::e2e::set_exact_lens(&mut profile, &p.seq.scene.camera);
            let size = trax_tests::slides::SIZE;
            let mut pipe = traxbox::daemon::pipeline(&profile, size)?;
            let params = traxbox::profile::params(&profile.tracker);
            let lin = Linear::new(params.gamma);
            let lens = p.seq.scene.camera.model();
            let seq = p.seq.clone();
            let script: trax_sim::source::Script = Box::new(move |f, scene| {
                *scene = seq.scene_at(f as f64 / FPS - SETTLE_S);
            });
            let mut src = SimSource::new(p.seq.scene.clone(), p.seed)?
                .with_script(script)
                .with_limit(p.frames);
            let mut f = 0u64;
            let mut pixels = vec![0u8; size.0 * size.1];
            while let Some(frame) = src.next_frame()? {
                let view = frame.view;
                let ts = frame.timestamp_us;
                for (i, px) in pixels.iter_mut().enumerate() {
                    *px = view.get(i % size.0, i / size.0);
                }
                let tags = pipe.process(&view, ts)?.tags().to_vec();
                let t = f as f64 / FPS - SETTLE_S;
                let truth = src.last_truth();
                for (ci, s) in &p.seq.slides {
                    if t <= s.start_s || t >= s.stop_s() {
                        continue;
                    }
                    let tt = &truth.tags[*ci];
                    let [cx, cy] = centre(&tt.corners);
                    let side = (tt.corners[0][0] - tt.corners[1][0])
                        .hypot(tt.corners[0][1] - tt.corners[1][1]);
                    let near = tags.iter().filter(|r| r.id == tt.id).find_map(|r| {
                        let cs = r.corners?;
                        let e = centre(&cs.map(|c| [f64::from(c[0]), f64::from(c[1])]));
                        Some((r.state, (e[0] - cx).hypot(e[1] - cy) < 0.1 * side))
                    });
                    let reported = match near {
                        Some((TrackState::Seen, true)) => {
                            *tally.entry("seen".into()).or_default() += 1;
                            continue;
                        }
                        Some((st, at)) => {
                            format!("{st:?} {}", if at { "at its place" } else { "elsewhere" })
                        }
                        None => match tags.iter().find(|r| r.id == tt.id) {
                            Some(r) => format!("{:?}, no corners", r.state),
                            None => "not reported".into(),
                        },
                    };
                    let grey = GrayView::grey(&pixels, size.0, size.1)?;
                    let frames = Frames {
                        view: grey,
                        levels: grey,
                        noisy: false,
                    };
                    let cfg = DecodeConfig {
                        params: &params,
                        linear: &lin,
                        lens: Some(&lens),
                    };
                    let q: [[f32; 2]; 4] = tt.corners.map(|c| [c[0] as f32, c[1] as f32]);
                    let expect = partial::Expect::Known {
                        id: tt.id,
                        shaped: true,
                    };
                    let why = match partial::read_why(&frames, &cfg, &q, expect) {
                        Ok(_) => "truth reads",
                        Err(e) => e,
                    };
                    if verbose {
                        eprintln!(
                            "{} seed {seed} frame {f} card {} ({side:.0} px): {reported} | {why} | truth {:?}",
                            sc.name(),
                            tt.id,
                            q.map(|c| [c[0].round() as i32, c[1].round() as i32])
                        );
                    }
                    *tally.entry(format!("{reported} | {why}")).or_default() += 1;
                }
                f += 1;
            }
        }
    }
    let total: usize = tally.values().sum();
    let mut rows: Vec<_> = tally.into_iter().collect();
    rows.sort_by_key(|r| std::cmp::Reverse(r.1));
    println!("card slide frames: {total} ({})", set.name());
    println!("frames  share  reported | from the true outline");
    for (key, k) in rows {
        println!("{k:6}  {:.3}  {key}", k as f64 / total.max(1) as f64);
    }
    Ok(())
}
