//! Black-box games through pixels, short: the simulator renders every frame of a table on
//! which a scripted player plays, the real daemon tracks it and streams over a pty, the real
//! game runs, and the judge classifies the ending against the truth.
//!
//! Positive controls: each game ends by a fault the script makes on purpose after a few
//! pieces; the judge must name exactly that player ending, and nothing before it may end
//! the game (no program ending).
//!
//! Negative controls: a careful player, and a known box fault put into the box's stream on
//! the first card laid after two pieces (the card dropped, its pose 12 mm off, its ID
//! swapped with a card of another kind, its old place held as a ghost after it was taken
//! away); the judge must call the ending the program's and must have seen the fault.

use trax_sim::Scenario;
use trax_tests::blackbox::script::Deliberate;
use trax_tests::blackbox::{
    run_game, Class, Faults, GameOutcome, GameSpec, InjectedFault, Injection, RunOptions,
};

fn play(spec: GameSpec, deliberate: (u32, Deliberate)) -> GameOutcome {
    play_with(spec, Some(deliberate), None)
}

fn play_with(
    spec: GameSpec,
    deliberate: Option<(u32, Deliberate)>,
    inject: Option<Injection>,
) -> GameOutcome {
    let opts = RunOptions {
        faults: Faults::careful(deliberate),
        max_frames: 30 * 60,
        verbose: true,
        inject,
    };
    let g = run_game(&spec, &opts).expect("the game runs");
    println!(
        "seed {} {} camera {:.0} mm {:.0} deg: {} / {} ({}), score {}, {} pieces, {} frames, {:.0} s",
        g.seed,
        g.scenario,
        g.camera[0],
        g.camera[1],
        g.verdict.class.name(),
        g.verdict.cause,
        g.game_ending,
        g.score,
        g.pieces_crossed,
        g.frames,
        g.wall_s
    );
    println!("box faults: {:?}", g.box_faults);
    g
}

const CONTROL_TABLE: GameSpec = GameSpec {
    seed: 1,
    scenario: Scenario::Indirect,
    height_mm: 650.0,
    tilt_deg: 10.0,
};

/// A negative control: `fault` injected after two pieces must end the game as the
/// program's, and the judge must have seen `seen` (a box fault of that kind).
fn negative_control(fault: InjectedFault, seen: &str) {
    let g = play_with(
        CONTROL_TABLE,
        None,
        Some(Injection {
            after_pieces: 2,
            fault,
        }),
    );
    assert!(g.injected, "the fault never came into play: {g:?}");
    assert_eq!(g.verdict.class, Class::Program, "{fault:?}: {g:?}");
    assert!(
        g.box_faults.iter().any(|f| f.kind == seen),
        "{fault:?}: the judge never saw a {seen:?}: {:?}",
        g.box_faults
    );
    assert!(g.pieces_crossed >= 2, "{g:?}");
}

#[test]
fn negative_control_a_track_dropped_from_the_stream_is_a_program_ending() {
    negative_control(InjectedFault::DropTrack, "track dropped");
}

#[test]
fn negative_control_a_pose_12_mm_off_is_a_program_ending() {
    negative_control(InjectedFault::Offset, "pose offset");
}

#[test]
fn negative_control_an_id_swapped_is_a_program_ending() {
    negative_control(InjectedFault::SwapId, "ID swapped");
}

#[test]
fn negative_control_a_ghost_held_after_removal_is_a_program_ending() {
    negative_control(InjectedFault::Ghost, "ghost");
}

#[test]
fn positive_control_a_track_laid_25_mm_out_is_a_player_ending_misplaced() {
    let g = play(CONTROL_TABLE, (3, Deliberate::Misplace));
    assert_eq!(g.deliberate, Some(Deliberate::Misplace), "{g:?}");
    assert_eq!(
        (g.verdict.class, g.verdict.cause.as_str()),
        (Class::Player, "misplaced"),
        "{g:?}"
    );
    assert!(g.pieces_crossed >= 3, "{g:?}");
}

#[test]
fn positive_control_a_deliberate_miss_after_three_pieces_is_a_player_ending_no_track_in_time() {
    let spec = GameSpec {
        seed: 1,
        scenario: Scenario::Indirect,
        height_mm: 650.0,
        tilt_deg: 10.0,
    };
    let g = play(spec, (3, Deliberate::Miss));
    assert_eq!(
        g.deliberate,
        Some(Deliberate::Miss),
        "the script never missed"
    );
    assert_eq!(
        (g.verdict.class, g.verdict.cause.as_str()),
        (Class::Player, "no track in time"),
        "{g:?}"
    );
    assert_eq!(g.game_ending, "no track ahead");
    // The train crossed the station and the three pieces laid before the miss.
    assert!(g.pieces_crossed >= 3, "{g:?}");
    assert!(g.score >= 300, "{g:?}");
}

#[test]
fn positive_control_a_deliberate_wrong_turn_in_gradient_light_is_a_player_ending_wrong_orientation()
{
    let spec = GameSpec {
        seed: 6,
        scenario: Scenario::Gradient,
        height_mm: 740.0,
        tilt_deg: 20.0,
    };
    let g = play(spec, (2, Deliberate::WrongTurn));
    assert_eq!(g.deliberate, Some(Deliberate::WrongTurn), "{g:?}");
    assert_eq!(
        (g.verdict.class, g.verdict.cause.as_str()),
        (Class::Player, "wrong orientation"),
        "{g:?}"
    );
    assert!(g.pieces_crossed >= 2 && g.score > 0, "{g:?}");
}

/// Black-box game 182 (dim, camera 600 mm up): the player laid the next track past the
/// lower edge of the camera's view, half of it outside the image, and the judge took the
/// box's not reading it for the program's fault. A track no camera can see is out of reach.
#[test]
fn a_track_laid_past_the_edge_of_the_cameras_view_is_out_of_reach() {
    use trax_sim::render::Renderer;
    use trax_sim::scene::Scene;
    use trax_tests::blackbox::judge::in_camera_view;
    let mut scene = Scene::board_default(Scenario::Indirect);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let i = 3;
    let (mut inside, mut outside) = (0, 0);
    for step in 0..40 {
        scene.tags[i].y_mm = -10.0 * step as f64;
        let truth = renderer.render(&scene, 1).expect("render");
        // The truth: every corner of the outer square projects inside the image.
        let seen = truth.tags[i].corners.iter().all(|c| {
            c[0] >= 1.0 && c[1] >= 1.0 && c[0] <= w as f64 - 2.0 && c[1] <= h as f64 - 2.0
        });
        assert_eq!(
            in_camera_view(&scene, i),
            seen,
            "tag at y {} mm",
            scene.tags[i].y_mm
        );
        if seen {
            inside += 1;
        } else {
            outside += 1;
        }
    }
    assert!(inside > 5 && outside > 5, "{inside} in view, {outside} out");
}

#[test]
fn a_track_with_a_corner_under_a_forearm_is_hidden_not_missed() {
    use trax_sim::render::Renderer;
    use trax_sim::scene::{Hand, Scene};
    use trax_tests::blackbox::script::{covered, outline_hidden};
    use trax_tracker::{Detector, GrayView, Limits, Params};
    let mut scene = Scene::board_default(Scenario::Indirect);
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut renderer = Renderer::new(w, h).expect("renderer");
    let mut det = Detector::boxed(w, h, Params::default(), Limits::default()).expect("storage");
    // (hidden by the rule, read by the box, visible by the old rule: centre or 2 corners).
    let mut seen = Vec::new();
    for i in 3..8 {
        let t = scene.tags[i];
        let half = t.size_mm / 2.0;
        let corners = [(-half, -half), (half, -half), (half, half), (-half, half)];
        let corner = t.to_world([-half, -half, 0.0]);
        let (dx, dy) = (corner[0] - t.x_mm, corner[1] - t.y_mm);
        let n = (dx * dx + dy * dy).sqrt();
        let (ux, uy) = (dx / n, dy / n);
        // A forearm coming in along the tag's diagonal towards its first corner, 2 mm a step,
        // until the hand is over the tag's centre.
        for step in 0..40 {
            let dist = 140.0 - 2.0 * step as f64;
            let mut hand = Hand::new(corner[0] + ux * dist, corner[1] + uy * dist, 0.0);
            hand.angle_deg = (-uy).atan2(-ux).to_degrees();
            scene.hands = vec![hand];
            let (centre, points) = outline_hidden(&scene, i).expect("tag");
            if points == 0 && !centre {
                continue;
            }
            if centre {
                break;
            }
            let truth = renderer.render(&scene, 5).expect("render");
            let view = GrayView::grey(renderer.pixels(), w, h).expect("view");
            let tt = &truth.tags[i];
            let read = det.detect(&view).expect("detect").iter().any(|d| {
                d.id == tt.id
                    && (0..4).all(|c| {
                        let dx = d.corners[c][0] as f64 - tt.corners[c][0];
                        let dy = d.corners[c][1] as f64 - tt.corners[c][1];
                        dx * dx + dy * dy < 9.0
                    })
            });
            let old_corners = corners
                .iter()
                .filter(|(x, y)| {
                    let p = t.to_world([*x, *y, 0.0]);
                    hand.sdf(p[0], p[1]) < 0.0
                })
                .count();
            let old_visible = hand.sdf(t.x_mm, t.y_mm) >= 0.0 && old_corners < 2;
            seen.push((covered(&scene, i), read, old_visible));
        }
    }
    let count = |f: &dyn Fn(&(bool, bool, bool)) -> bool| seen.iter().filter(|s| f(s)).count();
    let hidden = count(&|s| s.0);
    let hidden_read = count(&|s| s.0 && s.1);
    let touched = count(&|s| !s.0);
    let touched_read = count(&|s| !s.0 && s.1);
    let missed_old_visible = count(&|s| !s.1 && s.2);
    println!(
        "{} places: hidden {hidden} (read {hidden_read}), tip touched {touched} (read \
         {touched_read}), unread but visible by the old rule {missed_old_visible}",
        seen.len()
    );
    // Hidden by the rule. Since the tracker reads tags through a cover (trax-tracker's steps
    // 4-6) it reads some of these; the judge's grey "track hidden" therefore also needs the
    // box never to have reported the tag where it lies (`BoxWatch::seen_placed`).
    assert!(hidden >= 40, "{seen:?}");
    // Only a corner's tip under the hand: not hidden, and the box reads most of them.
    assert!(touched >= 5 && touched_read * 3 >= touched * 2, "{seen:?}");
    // The old rule blamed the box for tags it could not see: 31 of these places (the box
    // reading 42 of the 73 hidden ones; before the tracker's step 6 found tags from their
    // interiors it read fewer, and the old rule blamed it for 40 or more).
    assert!(missed_old_visible >= 20, "{seen:?}");
}
