//! The game set on a table: a seed in, the scene the virtual camera renders out.
//!
//! The layout is the demo's (board tags at the corners of a 420 x 300 mm play area, the
//! start tag out of view, 12 track tags in trays left and right of the board); the room is
//! drawn per game: one of the six lighting scenarios, a lens, tone curve, noise and gloss
//! from [`trax_sim::Domain`], and a camera height and tilt from a few typical set-ups,
//! raised when the lens is too narrow to see the whole set.

use trax_demo::player::{BoardFrame, DemoPlayer};
use trax_sim::{Domain, Scenario, Scene};

/// Camera heights the set-ups start from (mm): the box on a shelf to the box on a stand.
pub const HEIGHTS_MM: [f64; 4] = [560.0, 650.0, 740.0, 830.0];
/// Camera tilts from straight down (degrees): the box overhead to the box at the table edge.
pub const TILTS_DEG: [f64; 4] = [0.0, 10.0, 20.0, 30.0];
/// Pixels kept free around every card so that no tag touches the image border.
const VIEW_MARGIN_PX: f64 = 6.0;
/// Half the side of a card (tag and quiet zone), mm.
const CARD_HALF_MM: f64 = 30.0;

/// The three fixed sets of game seeds, chosen and written down before any was first run.
/// Game k (from 1) of a set plays seed `base + k - 1`:
/// - [`SeedSet::Tuning`]: seeds 1, 2, 3, ... (games 1-200 are seeds 1-200, the harness's
///   first 200 games): to find and fix faults;
/// - [`SeedSet::HeldOut`]: seeds 1_000_001, 1_000_002, ...: the figures reported;
/// - [`SeedSet::Verdict`]: seeds 2_000_001, 2_000_002, ...: run only once an issue is
///   resolved, and reported as it comes out.
///
/// Scenarios go in turn by game (game k plays `Scenario::ALL[(k - 1) % 6]`) and the camera
/// set-up is drawn from the seed, as for every set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SeedSet {
    /// Seeds to find and fix faults on.
    Tuning,
    /// Seeds to report.
    HeldOut,
    /// Seeds run once at the end.
    Verdict,
}

impl SeedSet {
    /// The name on the command line and in the JSON report.
    pub fn name(self) -> &'static str {
        match self {
            SeedSet::Tuning => "tuning",
            SeedSet::HeldOut => "held-out",
            SeedSet::Verdict => "verdict",
        }
    }

    /// The set named `name`.
    pub fn from_name(name: &str) -> Option<SeedSet> {
        match name {
            "tuning" => Some(SeedSet::Tuning),
            "held-out" => Some(SeedSet::HeldOut),
            "verdict" => Some(SeedSet::Verdict),
            _ => None,
        }
    }

    /// Seed of the set's first game.
    pub fn base(self) -> u64 {
        match self {
            SeedSet::Tuning => 1,
            SeedSet::HeldOut => 1_000_001,
            SeedSet::Verdict => 2_000_001,
        }
    }

    /// Game `index` (from 0) of the set.
    pub fn game(self, index: u64) -> GameSpec {
        GameSpec::nth(self.base(), index)
    }
}

/// One game's table: which seed, light and camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GameSpec {
    /// Seed of everything random in the game (room, noise, player, deal).
    pub seed: u64,
    /// Lighting scenario.
    pub scenario: Scenario,
    /// Camera height before it is raised to fit the set (mm).
    pub height_mm: f64,
    /// Camera tilt (degrees).
    pub tilt_deg: f64,
}

impl GameSpec {
    /// Game `index` of a run starting at `base_seed`: scenarios in turn, the camera set-up
    /// drawn from the seed.
    pub fn nth(base_seed: u64, index: u64) -> Self {
        let seed = base_seed.wrapping_add(index);
        let mix = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 32;
        GameSpec {
            seed,
            scenario: Scenario::ALL[(index % Scenario::ALL.len() as u64) as usize],
            height_mm: HEIGHTS_MM[(mix % 4) as usize],
            tilt_deg: TILTS_DEG[((mix >> 8) % 4) as usize],
        }
    }
}

/// The laid-out table: the scene and where everything belongs.
#[derive(Clone, Debug)]
pub struct Table {
    /// The scene as the first frame renders it (board tags not yet laid).
    pub scene: Scene,
    /// Board frame <-> table frame, from the board tags' true places.
    pub frame: BoardFrame,
    /// Tray slots beside the board (table mm).
    pub tray: Vec<[f64; 2]>,
    /// Scene indices of the three board tags and where each belongs (table mm).
    pub board: [(usize, [f64; 2]); 3],
    /// Scene index of the start tag.
    pub start_idx: usize,
    /// Scene indices of the track tags.
    pub track_idx: Vec<usize>,
}

/// Where a tag waits out of view (table mm).
pub const AWAY: [f64; 2] = [3000.0, 3000.0];

/// Builds game `spec`'s table.
pub fn build(spec: &GameSpec) -> Result<Table, String> {
    let (mut scene, demo) = DemoPlayer::new(spec.seed, 0.0);
    let frame = *demo.board_frame();
    let tray = demo.tray().to_vec();
    let domain = Domain::default();
    let base = Scene::new(
        domain.lens(spec.seed, scene.camera.width, scene.camera.height),
        scene.placement,
        spec.scenario,
    );
    scene.camera = base.camera;
    scene.scenario = spec.scenario;
    scene.surface = base.surface;
    scene.texture_seed = spec.seed ^ 0x7ab1e;
    scene.placement.tilt_deg = spec.tilt_deg;
    scene.placement.yaw_deg = 0.0;
    // Raise the camera until every card, trays included, is in view.
    let mut h = spec.height_mm;
    loop {
        scene.placement.height_mm = h;
        if all_in_view(&scene) {
            break;
        }
        h += 20.0;
        if h > 1600.0 {
            return Err(format!(
                "game {}: no camera height up to 1600 mm shows the whole set (tilt {} deg)",
                spec.seed, spec.tilt_deg
            ));
        }
    }
    domain.light_scene(spec.seed, &mut scene);
    scene.validate().map_err(|e| e.to_string())?;
    let mut board = [(0, [0.0; 2]); 3];
    for (k, b) in board.iter_mut().enumerate() {
        let i = scene
            .tags
            .iter()
            .position(|t| t.id == k as u16)
            .ok_or("the demo set has no board tags")?;
        *b = (i, [scene.tags[i].x_mm, scene.tags[i].y_mm]);
    }
    let start_idx = scene
        .tags
        .iter()
        .position(|t| t.id == 3)
        .ok_or("the demo set has no start tag")?;
    let track_idx = (0..scene.tags.len())
        .filter(|&i| scene.tags[i].id >= 4)
        .collect();
    // The player lays the board: its tags start out of view.
    for (i, _) in board {
        scene.tags[i].x_mm = AWAY[0];
        scene.tags[i].y_mm = AWAY[1];
    }
    scene.tags[start_idx].x_mm = AWAY[0];
    scene.tags[start_idx].y_mm = AWAY[1];
    Ok(Table {
        scene,
        frame,
        tray,
        board,
        start_idx,
        track_idx,
    })
}

/// Whether the whole card of every tag (board, trays, the whole play area) is in view.
fn all_in_view(scene: &Scene) -> bool {
    let (hx, hy) = (
        trax_sim::scene::BOARD_AREA_MM[0] / 2.0 + CARD_HALF_MM,
        trax_sim::scene::BOARD_AREA_MM[1] / 2.0 + CARD_HALF_MM,
    );
    let mut pts = vec![[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]];
    for t in scene.tags.iter().filter(|t| t.x_mm.hypot(t.y_mm) < 1000.0) {
        for (dx, dy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            pts.push([t.x_mm + dx * CARD_HALF_MM, t.y_mm + dy * CARD_HALF_MM]);
        }
    }
    let cam = &scene.camera;
    pts.iter().all(|p| {
        cam.project(scene.placement.to_camera([p[0], p[1], 0.0]))
            .is_some_and(|[u, v]| {
                u >= VIEW_MARGIN_PX
                    && v >= VIEW_MARGIN_PX
                    && u <= cam.width as f64 - 1.0 - VIEW_MARGIN_PX
                    && v <= cam.height as f64 - 1.0 - VIEW_MARGIN_PX
            })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_seed_sets_are_the_written_formulas_and_never_meet() {
        let seeds = |s: SeedSet| (0..200).map(|k| s.game(k).seed).collect::<Vec<_>>();
        assert_eq!(seeds(SeedSet::Tuning), (1..=200).collect::<Vec<u64>>());
        assert_eq!(
            seeds(SeedSet::HeldOut),
            (1_000_001..=1_000_200).collect::<Vec<u64>>()
        );
        assert_eq!(
            seeds(SeedSet::Verdict),
            (2_000_001..=2_000_200).collect::<Vec<u64>>()
        );
        for s in [SeedSet::Tuning, SeedSet::HeldOut, SeedSet::Verdict] {
            assert_eq!(SeedSet::from_name(s.name()), Some(s));
        }
    }

    #[test]
    fn every_set_up_shows_the_whole_set_with_tags_the_tracker_can_read() {
        for i in 0..24 {
            let spec = GameSpec::nth(100, i);
            let t = build(&spec).expect("table");
            let p = t.scene.placement;
            assert!(
                p.height_mm >= spec.height_mm && p.height_mm < 1200.0,
                "{p:?}"
            );
            // A 50 mm tag straight below must stay above 20 px across.
            let px = 50.0 * t.scene.camera.fx / p.height_mm;
            assert!(
                px > 20.0,
                "game {i}: tags {px:.0} px at {:.0} mm",
                p.height_mm
            );
            assert_eq!(t.scene.scenario, Scenario::ALL[(i % 6) as usize]);
        }
    }
}
