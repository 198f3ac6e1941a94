//! Black-box games through pixels, short: the simulator renders every frame of a table on
//! which a scripted player plays, the real daemon tracks it and streams over a pty, the real
//! game runs, and the judge classifies the ending against the truth.
//!
//! Each game here ends by a fault the script makes on purpose after a few pieces; the judge
//! must name exactly that fault, and nothing before it may end the game (no program ending).

use trax_sim::Scenario;
use trax_tests::blackbox::script::Deliberate;
use trax_tests::blackbox::{run_game, Class, Faults, GameSpec, RunOptions};

fn play(spec: GameSpec, deliberate: (u32, Deliberate)) -> trax_tests::blackbox::GameOutcome {
    let opts = RunOptions {
        faults: Faults::careful(Some(deliberate)),
        max_frames: 30 * 60,
        verbose: true,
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
    g
}

#[test]
fn deliberate_miss_after_three_pieces_is_a_player_ending_no_track_in_time() {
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
fn deliberate_wrong_turn_in_gradient_light_is_a_player_ending_wrong_orientation() {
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
