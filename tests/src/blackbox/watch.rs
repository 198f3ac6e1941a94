//! What the box got wrong: its reports, frame by frame, against the simulator's truth; and
//! the box faults the negative controls inject into its stream.
//!
//! [`BoxWatch`] looks at every frame's report as the game took it (after any injection) and
//! records each stretch of frames in which the box got a track card wrong:
//! - `track dropped`: a card that has lain still in view, flat and uncovered for
//!   [`SETTLE_S`](super::script::SETTLE_S) since it last moved, not reported at all (a
//!   covered one must be kept, Occluded);
//! - `pose offset`: such a card reported more than [`OFFSET_MM`] from where it lies;
//! - `ID swapped`: a report where a settled card of another ID lies and no card of its own;
//! - `ghost`: a report where no card of its ID lies, all of them still for a second, and its
//!   place in view (bare table or another card, not a hand);
//! - `free card not reported`: the player due to lay and the screen showing no free card,
//!   while a card lies free and still on the table, unreported.
//!
//! A stretch counts once it has lasted [`EPISODE_FRAMES`] frames, with its first frame. It
//! also keeps, per card, whether the box has reported it Seen where it lies since it last
//! moved: the judge's grey "track hidden" needs the box never to have seen it placed.

use std::collections::BTreeMap;

use host_game::game::{ConnectorRef, GameState, PieceId, TagState, TrackKind, Vec2};
use host_game::table::TableTag;
use serde::Serialize;
use trax_sim::Scene;
use trax_wire::msg::{PlanarPose, TagEntry};
use trax_wire::Frame;

use super::judge::{in_camera_view, MOTION_S};
use super::script::Script;

/// A settled card reported farther than this from where it lies (mm) is a pose fault: half
/// the game's 11 mm join, so that two such errors can break a join between true neighbours
/// (the box's own error is under 3-4 mm).
pub const OFFSET_MM: f64 = 5.5;
/// A report within this distance of a card (mm) is a report of that card.
const SAME_MM: f64 = 20.0;
/// A report of an ID with no card of that ID within this distance (mm) is of no card.
const NONE_MM: f64 = 40.0;
/// A fault must last this many frames to count (a sixth of a second at 30 fps).
pub const EPISODE_FRAMES: u32 = 5;

/// One thing the box got wrong.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BoxFault {
    /// Camera frame (from 1) the fault began at.
    pub frame: u64,
    /// What: "track dropped", "pose offset", "ID swapped", "ghost", "free card not reported".
    pub kind: &'static str,
    /// The tag ID concerned (for "ID swapped", the ID reported).
    pub tag: u16,
    /// A few words more (how far, under a hand, which card).
    pub detail: String,
}

/// The box's reports against the truth, frame by frame.
#[derive(Debug, Default)]
pub struct BoxWatch {
    /// (kind, ID) -> (first frame, frames so far, detail of the first frame).
    open: BTreeMap<(&'static str, u16), (u64, u32, String)>,
    faults: Vec<BoxFault>,
    /// Per scene tag: (the script's moved-since time seen last frame, reported Seen in place since).
    placed_seen: BTreeMap<usize, (f64, bool)>,
    /// The connection the player could not lay at because the box reported no free card.
    blocked: Option<ConnectorRef>,
}

impl BoxWatch {
    /// Compares frame `frame`'s report (`tags`, as the game took it) with the scene it was
    /// rendered from; `state` is the game's state, `script` the player.
    pub fn observe(
        &mut self,
        frame: u64,
        tags: &[TableTag],
        scene: &Scene,
        script: &Script,
        state: &GameState,
    ) {
        // Until the box has found the board it reports no board poses to compare.
        let Some(grid) = state.board else {
            return;
        };
        let bf = script.frame();
        let ids: Vec<u16> = script
            .track_tags()
            .iter()
            .filter_map(|&i| scene.tags.get(i).map(|t| t.id))
            .collect();
        let reports: Vec<(u16, TagState, [f64; 2])> = tags
            .iter()
            .filter(|t| ids.contains(&t.id))
            .filter_map(|t| {
                let [x, y, _] = t.planar?;
                Some((t.id, t.state, bf.to_table(Vec2::new(x, y))))
            })
            .collect();
        let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let mut now: Vec<(&'static str, u16, String)> = Vec::new();
        for &i in script.track_tags() {
            let Some(t) = scene.tags.get(i) else {
                continue;
            };
            let at = [t.x_mm, t.y_mm];
            let since = script.since_moved(i);
            let entry = self.placed_seen.entry(i).or_insert((since, false));
            if since < entry.0 {
                *entry = (since, false);
            }
            entry.0 = since;
            let visible = in_camera_view(scene, i) && t.lift_mm == 0.0 && !script.moving(i);
            if !visible {
                continue;
            }
            let mine = reports
                .iter()
                .filter(|r| r.0 == t.id)
                .map(|r| (dist(r.2, at), r.1))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if mine.is_some_and(|(d, s)| d < SAME_MM && s == TagState::Seen) {
                entry.1 = true;
            }
            if !script.settled(i) {
                continue;
            }
            match mine {
                Some((d, _)) if d < SAME_MM => {
                    // On the board, where poses make joins (beside it, in the trays, an
                    // error of the box's board frame grows with the distance and matters
                    // to no join).
                    let on_board = grid.contains(bf.to_board(at), 0.0);
                    if d > OFFSET_MM && on_board && mine.is_some_and(|m| m.1 == TagState::Seen) {
                        now.push(("pose offset", t.id, format!("{d:.1} mm")));
                    }
                }
                _ => {
                    let under = if super::script::covered(scene, i) {
                        "under a hand"
                    } else {
                        "in view"
                    };
                    now.push(("track dropped", t.id, under.to_string()));
                }
            }
        }
        for r in reports
            .iter()
            .filter(|r| matches!(r.1, TagState::Seen | TagState::Occluded))
        {
            let own: Vec<usize> = script
                .track_tags()
                .iter()
                .copied()
                .filter(|&i| scene.tags.get(i).is_some_and(|t| t.id == r.0))
                .collect();
            let near_own = own.iter().any(|&i| {
                let t = &scene.tags[i];
                dist([t.x_mm, t.y_mm], r.2) < NONE_MM
            });
            if near_own {
                continue;
            }
            let other = script.track_tags().iter().copied().find(|&i| {
                let t = &scene.tags[i];
                t.id != r.0 && script.settled(i) && dist([t.x_mm, t.y_mm], r.2) < 10.0
            });
            if let Some(j) = other {
                if r.1 == TagState::Seen {
                    now.push((
                        "ID swapped",
                        r.0,
                        format!("card {} reported as {}", scene.tags[j].id, r.0),
                    ));
                }
                continue;
            }
            let still = own
                .iter()
                .all(|&i| !script.moving(i) && script.since_moved(i) > 1.0);
            if still && !scene.hand_hides([r.2[0], r.2[1], 0.0]) {
                now.push(("ghost", r.0, format!("at ({:.0}, {:.0})", r.2[0], r.2[1])));
            }
        }
        // The player due to lay with no free card on the screen: is one on the table?
        self.blocked = None;
        if let Some(conn) = script.no_card() {
            if let Some(id) = unreported_free_card(scene, script, state, &reports) {
                now.push(("free card not reported", id, String::new()));
                self.blocked = Some(conn);
            }
        }
        self.open
            .retain(|k, _| now.iter().any(|(kind, id, _)| (*kind, *id) == *k));
        for (kind, id, detail) in now {
            let e = self.open.entry((kind, id)).or_insert((frame, 0, detail));
            e.1 += 1;
            if e.1 == EPISODE_FRAMES {
                self.faults.push(BoxFault {
                    frame: e.0,
                    kind,
                    tag: id,
                    detail: e.2.clone(),
                });
            }
        }
    }

    /// Everything the box got wrong so far, in order.
    pub fn faults(&self) -> &[BoxFault] {
        &self.faults
    }

    /// Whether the box has reported scene tag `idx` Seen where it lies since it last moved.
    pub fn seen_placed(&self, idx: usize) -> bool {
        self.placed_seen.get(&idx).is_some_and(|e| e.1)
    }

    /// Whether the player, due to lay at `conn`, finds no free card on the screen while the
    /// box leaves one on the table unreported (this frame, for [`EPISODE_FRAMES`] frames).
    pub fn blocked(&self, conn: ConnectorRef) -> bool {
        self.blocked == Some(conn)
            && self
                .open
                .get(&("free card not reported", self.open_free_id()))
                .is_some_and(|e| e.1 >= EPISODE_FRAMES)
    }

    fn open_free_id(&self) -> u16 {
        self.open
            .keys()
            .find(|k| k.0 == "free card not reported")
            .map_or(u16::MAX, |k| k.1)
    }
}

/// A track card lying free (not the train's, not on the route ahead), flat, still and in
/// view, that the box does not report at all, while the game shows no free card.
fn unreported_free_card(
    scene: &Scene,
    script: &Script,
    state: &GameState,
    reports: &[(u16, TagState, [f64; 2])],
) -> Option<u16> {
    let free_on_screen = state.pieces.iter().any(|p| {
        matches!(p.id, PieceId::Tag(_))
            && p.presence == host_game::game::Presence::Seen
            && !state.route_ahead.contains(&p.id)
            && p.kind != TrackKind::Random
    });
    if free_on_screen {
        return None;
    }
    let bf = script.frame();
    let route: Vec<[f64; 2]> = state
        .pieces
        .iter()
        .filter(|p| {
            state.route_ahead.contains(&p.id) || state.train.is_some_and(|t| t.piece == p.id)
        })
        .map(|p| bf.to_table(p.pose.pos))
        .collect();
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    script.track_tags().iter().copied().find_map(|i| {
        let t = scene.tags.get(i)?;
        let at = [t.x_mm, t.y_mm];
        let free = in_camera_view(scene, i)
            && t.lift_mm == 0.0
            && !script.moving(i)
            && script.since_moved(i) > MOTION_S
            && state.kind_of(t.id).is_some_and(|k| k != TrackKind::Random)
            && route.iter().all(|r| dist(*r, at) > SAME_MM);
        let reported = reports
            .iter()
            .any(|r| r.0 == t.id && dist(r.2, at) < SAME_MM);
        (free && !reported).then_some(t.id)
    })
}

/// A box fault put into the stream on purpose: the negative controls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InjectedFault {
    /// The card laid is dropped from every report.
    DropTrack,
    /// The card laid is reported [`INJECTED_OFFSET_MM`] farther out than it lies.
    Offset,
    /// The card laid is reported with the ID of a card of another kind.
    SwapId,
    /// The card laid is still reported where it lay before, as if never taken away.
    Ghost,
}

/// The pose error [`InjectedFault::Offset`] adds (mm): beyond the game's 11 mm join.
pub const INJECTED_OFFSET_MM: f32 = 12.0;

/// An injected fault: on the first card the player lays once the train has crossed
/// `after_pieces` pieces, from that frame on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Injection {
    /// Pieces crossed before the fault is armed.
    pub after_pieces: u32,
    /// Which fault.
    pub fault: InjectedFault,
}

/// The injection at work in one game.
#[derive(Debug)]
pub struct Injector {
    plan: Injection,
    /// Lays counted when armed; the next lay is the target.
    armed_at: Option<u32>,
    target: Option<Target>,
}

#[derive(Clone, Copy, Debug)]
struct Target {
    id: u8,
    /// The box's track number of the card.
    track: u8,
    /// Offset: board mm to add; Ghost: the pose to hold (with its track number); Swap: partner.
    offset: [f32; 2],
    held: Option<(u8, PlanarPose)>,
    partner: Option<u8>,
}

impl Injector {
    /// An injector for `plan`.
    pub fn new(plan: Injection) -> Self {
        Injector {
            plan,
            armed_at: None,
            target: None,
        }
    }

    /// After the player's move of this frame: arms, and picks the card laid.
    pub fn after_player(&mut self, state: &GameState, script: &Script, tags: &[TableTag]) {
        if self.target.is_some() {
            return;
        }
        let (lays, last) = script.last_lay();
        let Some(armed) = self.armed_at else {
            if state.pieces_crossed >= self.plan.after_pieces {
                self.armed_at = Some(lays);
            }
            return;
        };
        if lays == armed {
            return;
        }
        let Some((idx, to)) = last else {
            return;
        };
        let Some(id) = script.tag_id(idx) else {
            return;
        };
        let bf = script.frame();
        // The box's track of that card: its ID, nearest where the card lay before the lay.
        let Some(from) = script.lay_from() else {
            return;
        };
        let from_b = bf.to_board(from);
        let Some(report) = tags
            .iter()
            .filter(|t| t.id == id && t.planar.is_some())
            .min_by(|a, b| {
                let d = |t: &&TableTag| {
                    let [x, y, _] = t.planar.unwrap_or_default();
                    Vec2::new(x, y).distance(from_b)
                };
                d(a).total_cmp(&d(b))
            })
        else {
            return;
        };
        let mut target = Target {
            id: id as u8,
            track: report.track as u8,
            offset: [0.0, 0.0],
            held: None,
            partner: None,
        };
        match self.plan.fault {
            InjectedFault::DropTrack => {}
            InjectedFault::Offset => {
                // Farther out from where the card should go, so that the gap grows by it.
                let dest = bf.to_board([to[0], to[1]]);
                let dir = state.next_connection.map_or(Vec2::new(1.0, 0.0), |c| {
                    let want = c.pos + c.dir * (trax_demo::player::TILE_MM / 2.0);
                    let v = dest - want;
                    if v.length() > 0.5 {
                        v * (1.0 / v.length())
                    } else {
                        c.dir
                    }
                });
                target.offset = [dir.x * INJECTED_OFFSET_MM, dir.y * INJECTED_OFFSET_MM];
            }
            InjectedFault::SwapId => {
                let kind = state.kind_of(id);
                let want = match kind {
                    Some(TrackKind::Turn) => TrackKind::Straight,
                    _ => TrackKind::Turn,
                };
                target.partner = state
                    .ids_of(want)
                    .into_iter()
                    .find(|&p| p != id)
                    .map(|p| p as u8);
            }
            InjectedFault::Ghost => {
                target.held = report.planar.and_then(|[x, y, th]| {
                    Some((report.track as u8, PlanarPose::from_mm_deg(x, y, th)?))
                });
            }
        }
        self.target = Some(target);
    }

    /// Whether the fault is at work (its card chosen).
    pub fn active(&self) -> bool {
        self.target.is_some()
    }

    /// Puts the fault into one frame's report.
    pub fn apply(&self, f: &mut Frame) {
        let Some(t) = self.target else {
            return;
        };
        let mine = |e: &TagEntry| e.id == t.id && e.track == t.track;
        match self.plan.fault {
            InjectedFault::DropTrack => f.tags.retain(|e| !mine(e)),
            InjectedFault::Offset => {
                for e in f.tags.iter_mut().filter(|e| mine(e)) {
                    if let Some(p) = e.planar {
                        let [x, y] = p.mm();
                        e.planar =
                            PlanarPose::from_mm_deg(x + t.offset[0], y + t.offset[1], p.deg())
                                .or(Some(p));
                    }
                }
            }
            InjectedFault::SwapId => {
                let Some(other) = t.partner else {
                    return;
                };
                // The card laid read as the other (the thesis's "one tag improperly
                // detected as another").
                for e in f.tags.iter_mut().filter(|e| mine(e)) {
                    e.id = other;
                }
            }
            InjectedFault::Ghost => {
                let Some((track, pose)) = t.held else {
                    return;
                };
                f.tags.retain(|e| !mine(e));
                let _ = f.tags.push(TagEntry {
                    id: t.id,
                    track,
                    state: trax_wire::TagState::Seen,
                    planar: Some(pose),
                    camera: None,
                    quality: 200,
                    cover: None,
                });
            }
        }
    }
}
