//! Hands resting on tags, then a tag taken away: simulator -> daemon -> wire -> decoder.
//!
//! The default game board (16 tags) is rendered frame by frame at 30 fps. Two hands slide in
//! from the edges and rest for 10 s (300 frames) on the top and middle rows, hiding 6 tags;
//! at the end of the cover one tag that no hand touches is taken off the table; then the
//! hands leave. The real daemon tracks every frame and writes its packets to a file, which is
//! decoded with the wire crate's streaming decoder, as a host would. Against the simulator's
//! ground truth, every frame must show:
//! - every tag on the table (covered or not) reported Seen or Occluded, within 5 mm of its
//!   place, with the track number it had before the hands came;
//! - the removed tag gone within 15 frames;
//! - no tag reported where none is (same ID within 5 mm).
//!
//! Run in even indirect light and on a dark table (the other lightings are covered, frame by
//! frame, by the cover tests in firmware/tracker/tests/track.rs); about 12 s of CPU each in
//! the dev profile. Figures are printed with `--nocapture`.

use std::collections::BTreeMap;
use trax_model::BoardOnTable;
use trax_sim::scene::{Hand, Scenario, Scene, BOARD_AREA_MM};
use trax_sim::{FrameTruth, SimSource};
use trax_tests::e2e::SimFrames;
use trax_tracker::source::FrameSource;
use trax_wire::{Decoder, Msg, TagState};
use traxbox::daemon::{Daemon, Options, Step};

/// The hands arrive over frames 45..60 and rest until frame 360: 300 frames, 10 s.
const COVER: std::ops::Range<u64> = 60..360;
/// Frames the hands take to slide in or out.
const SLIDE: u64 = 15;
/// The uncovered tag is taken off the table at this frame (the cover's end).
const REMOVE_AT: u64 = 360;
/// The hands leave after the removal; the run ends a second later.
const LEAVE_AT: u64 = 375;
const FRAMES: u64 = 420;
/// Tracks are compared from here on (confirmed, table frame settled).
const CHECK_FROM: u64 = 15;

/// Resting places of the two hands (palm centre, finger direction): one over the top row
/// reaching in from the far side, one along the middle row reaching in from the left.
const HANDS: [(f64, f64, f64); 2] = [(-45.0, 85.0, -90.0), (110.0, 10.0, 0.0)];

/// Board point of a table point of `Scene::board_default` (origin at the upper-left tag).
fn to_board(x: f64, y: f64) -> [f64; 2] {
    BoardOnTable::centred(BOARD_AREA_MM).to_board([x, y])
}

/// Hand `k` at frame `f`: sliding in from 300 mm away, resting, sliding out; `None` when off.
fn hand_at(k: usize, f: u64) -> Option<Hand> {
    let (x, y, angle) = HANDS[k];
    let start = COVER.start - SLIDE;
    let away = if f < start || f >= LEAVE_AT + SLIDE {
        return None;
    } else if f < COVER.start {
        (COVER.start - f) as f64 / SLIDE as f64
    } else if f < LEAVE_AT {
        0.0
    } else {
        (f - LEAVE_AT) as f64 / SLIDE as f64
    };
    // Back along the forearm: the first hand comes from the far side (+y), the second
    // from the left (-x), as their owners reach in.
    let (dx, dy) = if k == 0 { (0.0, 300.0) } else { (-300.0, 0.0) };
    Some(Hand::new(x + dx * away, y + dy * away, angle))
}

/// Scene index of the tag taken away: the track tag at (135, -85), which no hand touches.
fn removed_index(scene: &Scene) -> usize {
    scene
        .tags
        .iter()
        .position(|t| (t.x_mm - 135.0).abs() < 1.0 && (t.y_mm + 85.0).abs() < 1.0)
        .expect("a track tag at (135, -85)")
}

/// Runs the daemon over the scripted sequence; returns the decoded Frames and Stats and
/// the ground truth of every frame.
fn run(
    profile: &mut board_config::Profile,
    scenario: Scenario,
    frames: u64,
    name: &str,
) -> (
    Vec<trax_wire::Frame>,
    Vec<trax_wire::Stats>,
    Vec<FrameTruth>,
) {
    let scene = Scene::board_default(scenario);
    let removed = removed_index(&scene);
    let removed_id = scene.tags[removed].id;
    let script: trax_sim::source::Script = Box::new(move |f, scene: &mut Scene| {
        scene.hands = (0..HANDS.len()).filter_map(|k| hand_at(k, f)).collect();
        if f == REMOVE_AT {
            // Scene order does not change for the other tags: the truth stays aligned.
            let i = removed_index(scene);
            assert_eq!(scene.tags[i].id, removed_id);
            scene.tags.remove(i);
        }
    });
    trax_tests::e2e::set_exact_lens(profile, &scene.camera);
    let mut src = SimFrames(
        SimSource::new(scene, 7)
            .expect("simulator")
            .with_script(script)
            .with_limit(frames),
    );
    let path =
        std::env::temp_dir().join(format!("traxbox-cover-{name}-{}.bin", std::process::id()));
    let sink: traxbox::spec::SinkSpec = format!("file:{}", path.display())
        .parse()
        .expect("file sink spec");
    let link = traxbox::sink::open(&sink, 115_200).expect("open the file sink");
    let mut daemon = Daemon::new(profile, src.size(), link, Options::default()).expect("daemon");
    let mut truths = Vec::new();
    while daemon.step(&mut src).expect("daemon step") != Step::End {
        truths.push(src.0.last_truth().clone());
    }
    let summary = daemon.finish();
    println!("{name}: {summary}");
    let bytes = std::fs::read(&path).expect("read the packets back");
    let _ = std::fs::remove_file(&path);
    let mut dec = Decoder::new();
    let (mut got, mut stats) = (Vec::new(), Vec::new());
    for &b in &bytes {
        match dec.push(b) {
            Some(Ok(Msg::Frame(f))) => got.push(f),
            Some(Ok(Msg::Stats(s))) => stats.push(s),
            Some(Ok(_)) | None => {}
            Some(Err(e)) => panic!("{name}: the daemon wrote a bad packet: {e:?}"),
        }
    }
    (got, stats, truths)
}

fn hands_then_a_tag_taken_away(scenario: Scenario) {
    let mut profile = board_config::Profile::default();
    let name = scenario.name();
    let (got, stats, truths) = run(&mut profile, scenario, FRAMES, name);
    assert_eq!(truths.len() as u64, FRAMES);
    assert_eq!(got.len() as u64, FRAMES, "a file sink keeps every frame");

    let first = Scene::board_default(scenario);
    let removed = removed_index(&first);
    let removed_place = to_board(first.tags[removed].x_mm, first.tags[removed].y_mm);
    let removed_id = first.tags[removed].id;
    // Track number of each scene tag (by its place) just before the hands come.
    let mut numbers: BTreeMap<usize, u8> = BTreeMap::new();
    let (mut checked, mut occluded, mut worst_mm) = (0usize, 0usize, 0.0f64);
    let mut hidden_in_cover = std::collections::BTreeSet::new();
    let mut gone_after = None;
    for f in got.iter().filter(|f| f.seq as u64 >= CHECK_FROM) {
        let seq = f.seq as u64;
        let truth = &truths[seq as usize];
        let scene_tags: Vec<usize> = (0..first.tags.len())
            .filter(|&i| i != removed || seq < REMOVE_AT)
            .collect();
        assert_eq!(scene_tags.len(), truth.tags.len());
        for (j, &i) in scene_tags.iter().enumerate() {
            let t = &truth.tags[j];
            assert_eq!(t.id, first.tags[i].id);
            let place = to_board(t.planar.x_mm, t.planar.y_mm);
            if COVER.contains(&seq) && t.visible < 0.5 {
                hidden_in_cover.insert(i);
            }
            let entry = f
                .tags
                .iter()
                .filter(|e| e.id as u16 == t.id)
                .filter_map(|e| e.planar.map(|p| (e, p.mm())))
                .map(|(e, p)| (e, (p[0] as f64 - place[0]).hypot(p[1] as f64 - place[1])))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((e, d)) = entry else {
                panic!(
                    "frame {seq}: tag {i} (id {}, visible {:.2}) not reported",
                    t.id, t.visible
                );
            };
            assert!(
                d <= 5.0,
                "frame {seq}: tag {i} (id {}, visible {:.2}) reported {d:.1} mm off",
                t.id,
                t.visible
            );
            assert!(
                matches!(e.state, TagState::Seen | TagState::Occluded),
                "frame {seq}: tag {i} is {:?}",
                e.state
            );
            occluded += (e.state == TagState::Occluded) as usize;
            if seq + 1 == COVER.start - SLIDE {
                numbers.insert(i, e.track);
            } else if let Some(&n) = numbers.get(&i) {
                assert_eq!(e.track, n, "frame {seq}: tag {i} changed its track number");
            }
            worst_mm = worst_mm.max(d);
            checked += 1;
        }
        // The removed tag: gone from its place within 15 frames.
        let at_removed_place = f.tags.iter().any(|e| {
            e.id as u16 == removed_id
                && e.planar.is_some_and(|p| {
                    let p = p.mm();
                    (p[0] as f64 - removed_place[0]).hypot(p[1] as f64 - removed_place[1]) < 20.0
                })
        });
        if seq >= REMOVE_AT && gone_after.is_none() && !at_removed_place {
            gone_after = Some(seq - REMOVE_AT + 1);
        }
        if gone_after.is_some() {
            assert!(!at_removed_place, "frame {seq}: the removed tag is back");
        }
        // No phantoms: every entry is a tag of this frame's truth, at its place.
        for e in &f.tags {
            let p = e
                .planar
                .expect("a planar pose once the table is known")
                .mm();
            let real = truth.tags.iter().any(|t| {
                let q = to_board(t.planar.x_mm, t.planar.y_mm);
                t.id == e.id as u16 && (p[0] as f64 - q[0]).hypot(p[1] as f64 - q[1]) <= 5.0
            });
            let grace = (REMOVE_AT..REMOVE_AT + 15).contains(&seq) && e.id as u16 == removed_id;
            assert!(
                real || grace,
                "frame {seq}: phantom tag id {} at ({:.0}, {:.0}) {:?}",
                e.id,
                p[0],
                p[1],
                e.state
            );
        }
    }
    let gone_after = gone_after.expect("the removed tag is still reported at the end");
    println!(
        "{name}: {checked} tag reports checked over {} frames: {occluded} Occluded, worst {worst_mm:.2} mm; \
         {} tags hidden during the cover ({hidden_in_cover:?}); removed tag gone after {gone_after} frames",
        FRAMES - CHECK_FROM,
        hidden_in_cover.len()
    );
    assert_eq!(numbers.len(), first.tags.len(), "every tag had a track");
    assert!(
        hidden_in_cover.len() >= 5,
        "the hands hid only {hidden_in_cover:?}"
    );
    // Each hidden tag was Occluded through most of the cover (the check above already
    // requires it reported in every frame).
    assert!(
        occluded >= hidden_in_cover.len() * (COVER.end - COVER.start) as usize * 9 / 10,
        "only {occluded} Occluded reports"
    );
    assert!(
        gone_after <= 15,
        "removed tag gone after {gone_after} frames"
    );
    // The hands have gone (frame 390): every tag is seen again, none is left Occluded.
    let end = got.last().expect("frames");
    assert_eq!(end.tags.len(), first.tags.len() - 1, "{:?}", end.tags);
    assert!(
        end.tags.iter().all(|e| e.state == TagState::Seen),
        "{:?}",
        end.tags
    );
    // No limit was hit on this scene, and the counters say so.
    let last = stats.last().expect("a Stats packet");
    assert_eq!(
        (
            last.frames_tags_limit,
            last.frames_contours_limit,
            last.frames_points_limit,
            last.tags_untracked,
            last.tags_unsent
        ),
        (0, 0, 0, 0, 0)
    );
}

#[test]
fn covered_tags_stay_through_10_s_of_hands_and_a_removed_tag_goes_within_15_frames() {
    hands_then_a_tag_taken_away(Scenario::Indirect);
}

/// The same on the nearly black table, where a hand is far brighter than the table.
#[test]
fn the_same_on_a_dark_table() {
    hands_then_a_tag_taken_away(Scenario::DarkBackground);
}

/// A tags-per-frame limit below the scene's 16 tags is counted in every frame's Stats.
#[test]
fn a_tags_per_frame_limit_that_is_hit_is_counted_in_stats() {
    let mut profile = board_config::Profile::default();
    profile.tracker.max_tags = Some(8);
    let frames = 30;
    let (got, stats, _) = run(&mut profile, Scenario::Indirect, frames, "limit");
    assert_eq!(got.len() as u64, frames);
    assert!(got.iter().all(|f| f.tags.len() <= 8));
    let last = stats.last().expect("a Stats packet");
    println!("limit 8 tags: {last:?}");
    assert_eq!(last.frames_tags_limit as u64, frames, "{last:?}");
    assert_eq!((last.frames_points_limit, last.tags_unsent), (0, 0));
}
