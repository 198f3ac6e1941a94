//! Cards slid by a fingertip: simulator -> daemon -> wire -> decoder (issue 27).
//!
//! Two tuning sequences of `trax_tests::slides` (docs/testing.md, section 3): seed 47014 on
//! the dark table (sequence 0 of `dark_background`) and seed 77035 in the gradient light
//! (sequence 0 of `gradient`), 4 and 5 pushes, each through the real daemon and the wire
//! crate's streaming decoder against the simulator's truth. The bounds are the figures the
//! box reaches on them today (results.md, section 4), with a little room; the targets
//! that are not met are printed, not asserted.
//!
//! The sequences' fingers take their skin tones from the simulator's full range (linear
//! reflectance 0.10-0.50, `trax_sim::skin_albedo`). On the dark table the fingers are dark
//! enough to cover the band's inner edge unseen, which the known track's read allows for
//! (`partial`'s inner-edge check skips the stretches beside a dark cover where the side kept
//! no profile): without that, 122/158 slide frames are followed there, and the test fails.
//! In the gradient light, a side a dark finger hides is placed from the track's last shape
//! (`partial`'s `place_side`, and the rule that takes a side stepping to a dark cover for the
//! cover): without those, 216/254 slide frames are followed, and the test fails.
//!
//! The test fails when tracking under a finger regresses: with the search for missed tracks
//! near their predicted places turned off (`budget_known_searches = 0`, which gives
//! `Pipeline`'s follow search no reads; `slide_eval tuning 1 --no-follow`), both tests
//! fail: on the dark table the slide frames followed fall from 157/158 to 79/158 (bound
//! 0.97), the stops within 1 mm from 3/3 to 2/3 (bound 3) and stale frames rise from 0 to
//! 22/845 (bound 0.005); in the gradient light the followed fall from 239/254 to 165/254
//! (bound 0.90), the stops from 5/6 to 4/6 (bound 5) and stale frames rise from 0 to
//! 60/1402.
//! About 19 s of CPU in the dev profile (the two tests run side by side); figures with
//! `--nocapture`.

use trax_sim::Scenario;
use trax_tests::slides::{measure, SeedSet};

fn check(scenario: Scenario, min_followed: f64, min_stops: usize, max_stale: f64) {
    let seed = SeedSet::Tuning.seed(scenario, 0);
    let profile = board_config::Profile::default();
    let sc = measure(seed, scenario, &profile).expect("the sequence runs");
    println!("{} seed {seed}:\n{}", scenario.name(), sc.summary());
    assert_eq!(sc.sequences, 1, "seed {seed} was skipped");
    for f in &sc.faults {
        println!("  {f:?}");
    }
    if sc.followed_share() < 0.9 {
        println!("  issue 27 target not met: slide frames followed >= 0.9");
    }
    if sc.stops_within < sc.slides {
        println!("  issue 27 target not met: every stop within 1 mm after 0.5 s");
    }
    if sc.stale_share() > 0.02 {
        println!("  issue 27 target not met: stale <= 2 %");
    }
    assert!(
        sc.followed_share() >= min_followed,
        "followed {}/{}",
        sc.slide_followed,
        sc.slide_frames
    );
    assert!(
        sc.stops_within >= min_stops,
        "stops {}/{}",
        sc.stops_within,
        sc.slides
    );
    assert!(
        sc.stale_share() <= max_stale,
        "stale {}/{}",
        sc.stale,
        sc.slid_card_frames
    );
    assert_eq!((sc.phantoms, sc.wrong_ids), (0, 0), "phantoms, wrong IDs");
}

#[test]
fn cards_slid_on_a_dark_table_are_followed_under_the_finger() {
    check(Scenario::DarkBackground, 0.97, 3, 0.005);
}

#[test]
fn cards_slid_in_a_gradient_light_are_followed_under_the_finger() {
    check(Scenario::Gradient, 0.90, 5, 0.005);
}
