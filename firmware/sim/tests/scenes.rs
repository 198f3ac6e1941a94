//! Scenarios, determinism, hands, motion blur, scene builders and bad arguments.

mod common;

use common::clean_scene;
use trax_model::source::FrameSource;
use trax_sim::{
    Camera, CameraPlacement, Hand, Renderer, Scenario, Scene, SimError, SimSource, TagPlacement,
};

const W: usize = 320;
const H: usize = 240;

fn mean(px: &[u8]) -> f64 {
    px.iter().map(|&p| p as f64).sum::<f64>() / px.len() as f64
}

#[test]
fn same_seed_same_bytes_other_seed_other_bytes() {
    let scene = Scene::random(9, Scenario::Dim, 6, W, H).unwrap();
    assert_eq!(scene, Scene::random(9, Scenario::Dim, 6, W, H).unwrap());
    let mut a = Renderer::new(W, H).unwrap();
    let mut b = Renderer::new(W, H).unwrap();
    let ta = a.render(&scene, 5).unwrap();
    let tb = b.render(&scene, 5).unwrap();
    assert_eq!(a.pixels(), b.pixels());
    assert_eq!(ta, tb);
    let first = a.pixels().to_vec();
    a.render(&scene, 6).unwrap();
    let differing = first.iter().zip(a.pixels()).filter(|(x, y)| x != y).count();
    assert!(
        differing > W * H / 4,
        "new noise seed changed only {differing} pixels"
    );
    let other = Scene::random(10, Scenario::Dim, 6, W, H).unwrap();
    assert_ne!(other.tags[0], scene.tags[0]);
}

#[test]
fn every_scenario_renders_and_looks_like_its_name() {
    let mut r = Renderer::new(W, H).unwrap();
    let mut stats = Vec::new();
    for sc in Scenario::ALL {
        let scene = Scene::random(3, sc, 8, W, H).unwrap();
        let truth = r.render(&scene, 1).unwrap();
        assert_eq!(truth.tags.len(), 8, "{}", sc.name());
        let px = r.pixels();
        let sat = px.iter().filter(|&&p| p >= 254).count();
        let mut sorted = px.to_vec();
        sorted.sort_unstable();
        let median = sorted[sorted.len() / 2] as f64;
        let max = sorted[sorted.len() - 1];
        stats.push((sc, mean(px), median, sat, max, scene));
    }
    let get = |s: Scenario| stats.iter().find(|x| x.0 == s).unwrap();
    let indirect = get(Scenario::Indirect);
    assert!(
        indirect.3 == 0,
        "indirect light saturates {} pixels",
        indirect.3
    );
    let dim = get(Scenario::Dim);
    assert!(
        dim.1 < indirect.1 / 2.5,
        "dim mean {} vs indirect {}",
        dim.1,
        indirect.1
    );
    let dark = get(Scenario::DarkBackground);
    assert!(
        dark.2 < 70.0 && dark.4 > 200,
        "dark background median {} max {}",
        dark.2,
        dark.4
    );
    let spot = get(Scenario::DirectSpot);
    assert!(spot.3 > 200, "direct spot saturates only {} pixels", spot.3);
    // Shadow and gradient: the light on the table differs a lot between parts of the view.
    for sc in [Scenario::HalfShadow, Scenario::Gradient] {
        let s = &get(sc).5;
        let l = s.lighting;
        let mut lo = f64::MAX;
        let mut hi = 0.0f64;
        for j in 0..10 {
            for i in 0..10 {
                let p = trax_sim::scene::pixel_on_table(
                    &s.camera,
                    &s.placement,
                    i as f64 * (W - 1) as f64 / 9.0,
                    j as f64 * (H - 1) as f64 / 9.0,
                )
                .unwrap();
                let e = l.irradiance(p[0], p[1]);
                lo = lo.min(e);
                hi = hi.max(e);
            }
        }
        assert!(
            hi / lo > 2.5,
            "{}: light varies only {lo:.2}..{hi:.2}",
            sc.name()
        );
    }
    let names: Vec<&str> = Scenario::ALL.iter().map(|s| s.name()).collect();
    assert_eq!(
        names,
        [
            "indirect",
            "dim",
            "dark_background",
            "direct_spot",
            "half_shadow",
            "gradient"
        ]
    );
    for n in names {
        assert_eq!(Scenario::from_name(n).unwrap().name(), n);
    }
}

#[test]
fn unknown_scenario_error_lists_the_valid_names() {
    let e = Scenario::from_name("sunny").unwrap_err().to_string();
    assert!(e.contains("\"sunny\""), "{e}");
    for s in Scenario::ALL {
        assert!(e.contains(s.name()), "{e}");
    }
}

#[test]
fn a_hand_over_a_tag_hides_it() {
    let cam = Camera::with_size(W, H);
    let mut scene = clean_scene(cam, CameraPlacement::default());
    scene.tags.push(TagPlacement::new(4, 0.0, 0.0, 0.0));
    scene.tags.push(TagPlacement::new(7, 120.0, 0.0, 0.0));
    let mut r = Renderer::new(W, H).unwrap();
    let bare = r.render(&scene, 1).unwrap();
    assert_eq!((bare.tags[0].visible, bare.tags[1].visible), (1.0, 1.0));
    let before = r.pixels().to_vec();
    // Palm right over tag 4, fingers away from the viewer.
    scene.hands.push(Hand::new(0.0, 0.0, 90.0));
    let covered = r.render(&scene, 1).unwrap();
    assert!(
        covered.tags[0].visible < 0.05,
        "visible {}",
        covered.tags[0].visible
    );
    assert_eq!(covered.tags[1].visible, 1.0);
    // The tag's centre pixel now shows skin, not its ink or paper.
    let c = covered.tags[0].corners;
    let (cx, cy) = ((c[0][0] + c[2][0]) / 2.0, (c[0][1] + c[2][1]) / 2.0);
    let i = cy.round() as usize * W + cx.round() as usize;
    assert_ne!(before[i], r.pixels()[i]);
    // Half covered: the fingertips reach over part of the tag.
    scene.hands[0] = Hand::new(0.0, -130.0, 90.0);
    let half = r.render(&scene, 1).unwrap();
    let v = half.tags[0].visible;
    assert!(v > 0.1 && v < 0.9, "fingertips leave {v} visible");
}

#[test]
fn moving_tags_smear_along_their_motion() {
    let cam = Camera::with_size(W, H);
    let mut scene = clean_scene(cam, CameraPlacement::default());
    // ID 0 has an empty bottom row: its inner border edges are clean steps to measure.
    let mut t = TagPlacement::new(0, 0.0, 0.0, 0.0);
    let mut r = Renderer::new(W, H).unwrap();
    // Pixels in the 20-80 % transition along the row through the bottom cell row, across
    // the inner left edge of the border (tag u = -15 mm).
    let ramp = |r: &Renderer, s: &Scene| {
        let a = common::project_tag_point(s, &s.tags[0], -24.0, -10.0);
        let b = common::project_tag_point(s, &s.tags[0], -2.0, -10.0);
        let y = a[1].round() as usize;
        let vals: Vec<f64> = (a[0].ceil() as usize..=b[0].floor() as usize)
            .map(|x| trax_sim::tone_inverse(r.pixels()[y * W + x] as f64))
            .collect();
        let lo = vals.iter().cloned().fold(f64::MAX, f64::min);
        let hi = vals.iter().cloned().fold(0.0, f64::max);
        vals.iter()
            .filter(|&&v| v > lo + 0.2 * (hi - lo) && v < lo + 0.8 * (hi - lo))
            .count()
    };
    scene.tags.push(t);
    let still = r.render(&scene, 1).unwrap();
    let sharp = ramp(&r, &scene);
    // 16 mm in a 16 ms exposure: about 7.5 px at 320 px wide and 600 mm.
    t.velocity_mm_s = [1000.0, 0.0];
    scene.tags[0] = t;
    let moving = r.render(&scene, 1).unwrap();
    let smeared = ramp(&r, &scene);
    assert_eq!(
        still.tags[0].corners, moving.tags[0].corners,
        "truth is the mid-exposure pose"
    );
    assert!(
        sharp <= 1 && smeared >= 3,
        "transition {smeared} px while moving vs {sharp} still"
    );
}

#[test]
fn random_scenes_keep_tags_apart_in_view_with_cycling_ids() {
    let scene = Scene::random(77, Scenario::Indirect, 20, 640, 480).unwrap();
    assert_eq!(scene.tags.len(), 20);
    let p = scene.placement;
    assert!((350.0..=700.0).contains(&p.height_mm) && (0.0..=40.0).contains(&p.tilt_deg));
    let first = scene.tags[0].id;
    for (k, t) in scene.tags.iter().enumerate() {
        assert_eq!(t.id as usize, (first as usize + k) % 13);
        for o in &scene.tags[k + 1..] {
            assert!(
                !trax_sim::scene::squares_overlap(t, o, 0.0),
                "tags {} and {} overlap",
                t.id,
                o.id
            );
        }
    }
    let truth = trax_sim::render::truth(&scene);
    assert!(truth.tags.iter().all(|t| t.visible == 1.0));
    assert!(matches!(
        Scene::random(1, Scenario::Indirect, 400, 640, 480),
        Err(SimError::TooManyTags { asked: 400, .. })
    ));
}

#[test]
fn board_default_is_the_game_set_in_view() {
    let scene = Scene::board_default(Scenario::Indirect);
    let ids: Vec<u16> = scene.tags.iter().map(|t| t.id).collect();
    assert_eq!(ids, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 4, 5, 6]);
    let (ul, ur, lr) = (&scene.tags[0], &scene.tags[1], &scene.tags[2]);
    assert_eq!(
        [ul.x_mm, ul.y_mm, ur.x_mm, ur.y_mm, lr.x_mm, lr.y_mm],
        [-210.0, 150.0, 210.0, 150.0, 210.0, -150.0]
    );
    let truth = trax_sim::render::truth(&scene);
    for t in &truth.tags {
        assert_eq!(t.visible, 1.0, "tag {} is not fully in view", t.id);
        assert!(t.contrast > 100.0, "tag {} contrast {}", t.id, t.contrast);
    }
    for (a, b) in scene
        .tags
        .iter()
        .enumerate()
        .flat_map(|(i, a)| scene.tags[i + 1..].iter().map(move |b| (a, b)))
    {
        assert!(
            !trax_sim::scene::squares_overlap(a, b, 0.0),
            "tags {} and {} overlap",
            a.id,
            b.id
        );
    }
}

#[test]
fn bad_arguments_are_errors_not_panics() {
    assert!(matches!(
        Renderer::new(0, 480),
        Err(SimError::BadSize { .. })
    ));
    assert!(matches!(
        Renderer::new(640, 9000),
        Err(SimError::BadSize { .. })
    ));
    let scene = Scene::random(1, Scenario::Indirect, 2, W, H).unwrap();
    let mut r = Renderer::new(640, 480).unwrap();
    let e = r.render(&scene, 1).unwrap_err();
    assert_eq!(
        e,
        SimError::SizeMismatch {
            renderer: (640, 480),
            camera: (W, H)
        }
    );
    let mut r = Renderer::new(W, H).unwrap();
    let mut bad = scene.clone();
    bad.tags[0].id = 13;
    assert_eq!(r.render(&bad, 1).unwrap_err(), SimError::UnknownTagId(13));
    let mut bad = scene.clone();
    bad.tags[0].x_mm = f64::NAN;
    assert!(matches!(r.render(&bad, 1), Err(SimError::BadTag(_))));
    let mut bad = scene.clone();
    bad.placement.tilt_deg = 95.0;
    assert!(matches!(r.render(&bad, 1), Err(SimError::BadCamera(_))));
    let mut bad = scene;
    bad.camera.fx = 0.0;
    assert!(matches!(r.render(&bad, 1), Err(SimError::BadCamera(_))));
    assert!(trax_sim::tag::rasterize(0, 5).is_err());
    assert_eq!(
        trax_sim::tag::rasterize(14, 50).unwrap_err(),
        SimError::UnknownTagId(14)
    );
    assert!(SimError::UnknownTagId(14).to_string().contains("0..=12"));
}

#[test]
fn sim_source_yields_frames_with_synthetic_time_and_truth() {
    let scene = Scene::random(4, Scenario::Indirect, 3, W, H).unwrap();
    let x0 = scene.tags[0].x_mm;
    let mut src = SimSource::new(scene, 1)
        .unwrap()
        .with_script(Box::new(|k, s: &mut Scene| s.tags[0].x_mm += k as f64))
        .with_limit(3);
    assert_eq!(src.size(), (W, H));
    let mut times = Vec::new();
    while let Some(f) = src.next_frame().unwrap() {
        assert_eq!((f.view.width(), f.view.height()), (W, H));
        times.push((f.sequence, f.timestamp_us));
        let _ = f;
        assert_eq!(src.last_truth().tags.len(), 3);
    }
    assert_eq!(times, [(0, 0), (1, 33_333), (2, 66_667)]);
    // The script moved tag 0 by 0 + 1 + 2 mm.
    assert_eq!(src.last_truth().tags[0].planar.x_mm, x0 + 3.0);
    assert!(SimSource::new(Scene::board_default(Scenario::Dim), 1)
        .unwrap()
        .with_fps(0.0)
        .is_err());
}
