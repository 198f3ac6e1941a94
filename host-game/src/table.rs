//! The table model: wire messages from the box in, the tags on the board in board coordinates out.
//!
//! The box reports every tracked tag in each Frame, covered ones included (state occluded,
//! with their last pose, or in hand when they went while moving, their last pose then no
//! resting place), so the model keeps exactly what the last Frame said, with how much of
//! each tag its pose was measured from (its cover), and adds two
//! things the game cannot do without: the last good planar pose of each physical tag (an
//! occluded or garbled entry without a pose is drawn at it), and planar poses for lifted
//! tags that arrive with a camera-frame pose only (mapped through the Board transform).
//! Hello (optics), Board (table frame) and Stats (fps, latency) are kept for the display.

use std::collections::HashMap;

use trax_model::board;
use trax_model::rotation::matrix_from_rotvec;
use trax_wire::{Board, CameraPose, Cover, Hello, Log, Msg, Stats};

use crate::game::{BoardCorners, LinkState, TagInput, TagState, TickInput, Vec2};
use crate::link;

/// One tag of the last Frame as the host keeps it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableTag {
    /// Dictionary ID.
    pub id: u16,
    /// The box's track number.
    pub track: u16,
    /// Seen, occluded, lifted or in hand (as the box reported it).
    pub state: TagState,
    /// Board pose (x mm, y mm, theta degrees), when known now or remembered.
    pub planar: Option<[f32; 3]>,
    /// True when `planar` is the remembered last pose, not one from this Frame.
    pub remembered: bool,
    /// Camera-frame pose when the box sent one.
    pub camera: Option<CameraPose>,
    /// Detection quality 0..=255.
    pub quality: u8,
    /// How much of the tag its pose was measured from (for a tag not in view, its last
    /// measurement); `None` when measured in full.
    pub cover: Option<Cover>,
}

impl TableTag {
    /// Whether its pose was measured in full: all four corners and the whole outline.
    pub fn measured_in_full(&self) -> bool {
        self.cover.is_none()
    }
}

/// What a message changed, so that callers can react (e.g. step the game once per Frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Applied {
    /// A Frame replaced the tag list.
    Frame,
    /// The optics arrived.
    Hello,
    /// The table frame arrived or changed.
    Board,
    /// New tracker statistics.
    Stats,
    /// A log line from the box.
    Log,
    /// Anything else (answers to commands).
    Other,
}

/// The tags on the table, the table frame and the box's health, from the box's messages.
#[derive(Clone, Debug, Default)]
pub struct TableModel {
    hello: Option<Hello>,
    board: Option<Board>,
    stats: Option<Stats>,
    last_log: Option<Log>,
    tags: Vec<TableTag>,
    remembered: HashMap<(u16, u16), [f32; 3]>,
    frames: u64,
    last_seq: Option<u32>,
    seq_gaps: u64,
    last_processing_us: u32,
    last_capture_us: u64,
}

/// The link's state as the game takes it: a lost port or an ended stream is "disconnected".
pub fn game_link_state(s: link::LinkState) -> LinkState {
    match s {
        link::LinkState::Connected => LinkState::Connected,
        link::LinkState::Stale => LinkState::Stale,
        link::LinkState::Reconnecting | link::LinkState::Ended => LinkState::Disconnected,
    }
}

impl TableModel {
    /// An empty model: no board, no tags.
    pub fn new() -> Self {
        Self::default()
    }

    /// Takes one message from the box.
    pub fn apply(&mut self, msg: &Msg) -> Applied {
        match msg {
            Msg::Hello(h) => {
                self.hello = Some(h.clone());
                Applied::Hello
            }
            Msg::Board(b) => {
                self.board = Some(*b);
                Applied::Board
            }
            Msg::Stats(s) => {
                self.stats = Some(*s);
                Applied::Stats
            }
            Msg::Log(l) => {
                self.last_log = Some(l.clone());
                Applied::Log
            }
            Msg::Frame(f) => {
                if let Some(last) = self.last_seq {
                    self.seq_gaps += u64::from(f.seq.wrapping_sub(last).saturating_sub(1));
                }
                self.last_seq = Some(f.seq);
                self.frames += 1;
                self.last_processing_us = f.processing_us;
                self.last_capture_us = f.capture_us;
                self.tags.clear();
                for e in &f.tags {
                    let key = (u16::from(e.id), u16::from(e.track));
                    let state = match e.state {
                        trax_wire::TagState::Seen => TagState::Seen,
                        trax_wire::TagState::Occluded => TagState::Occluded,
                        trax_wire::TagState::Lifted => TagState::Lifted,
                        trax_wire::TagState::InHand => TagState::InHand,
                    };
                    let fresh = e
                        .planar
                        .map(|p| {
                            let [x, y] = p.mm();
                            [x, y, p.deg()]
                        })
                        .or_else(|| e.camera.and_then(|c| self.camera_to_board(&c)));
                    let (planar, remembered) = match fresh {
                        Some(p) => {
                            self.remembered.insert(key, p);
                            (Some(p), false)
                        }
                        None => (self.remembered.get(&key).copied(), true),
                    };
                    self.tags.push(TableTag {
                        id: key.0,
                        track: key.1,
                        state,
                        planar,
                        remembered: remembered && planar.is_some(),
                        camera: e.camera,
                        quality: e.quality,
                        cover: e.cover,
                    });
                }
                // Forget tags the box no longer reports, so a new tag on a reused track
                // number cannot inherit an old pose.
                let live: Vec<(u16, u16)> = self.tags.iter().map(|t| (t.id, t.track)).collect();
                self.remembered.retain(|k, _| live.contains(k));
                Applied::Frame
            }
            _ => Applied::Other,
        }
    }

    /// A camera-frame tag pose in board coordinates, through the Board transform.
    fn camera_to_board(&self, c: &CameraPose) -> Option<[f32; 3]> {
        let b = self.board?;
        let r = matrix_from_rotvec(b.camera_from_board.rotvec_rad());
        let tag_r = matrix_from_rotvec(c.rotvec_rad());
        board::planar_from_camera(&r, b.camera_from_board.t_mm(), &tag_r, c.t_mm())
    }

    /// The tags of the last Frame.
    pub fn tags(&self) -> &[TableTag] {
        &self.tags
    }

    /// The game's view of the tags: every tag with a board pose (a tag seen before the
    /// board is known has none and is left out).
    pub fn inputs(&self) -> Vec<TagInput> {
        self.tags
            .iter()
            .filter_map(|t| {
                let [x, y, th] = t.planar?;
                Some(TagInput {
                    id: t.id,
                    track: t.track,
                    state: t.state,
                    x_mm: x,
                    y_mm: y,
                    theta_deg: th,
                })
            })
            .collect()
    }

    /// The board corners from the last Board message.
    pub fn board_corners(&self) -> Option<BoardCorners> {
        let b = self.board?;
        let v = |i: usize| {
            let [x, y] = board::from_tenth_mm(b.corners[i]);
            Vec2::new(x, y)
        };
        Some(BoardCorners {
            upper_left: v(0),
            upper_right: v(1),
            lower_right: v(2),
            lower_left: v(3),
        })
    }

    /// One tick's game input from `inputs` (see [`TableModel::inputs`]) and the link state.
    pub fn tick_input<'a>(&self, inputs: &'a [TagInput], link: link::LinkState) -> TickInput<'a> {
        TickInput {
            tags: inputs,
            board: self.board_corners(),
            link: game_link_state(link),
        }
    }

    /// The box's optics, once its Hello arrived.
    pub fn hello(&self) -> Option<&Hello> {
        self.hello.as_ref()
    }

    /// The table frame, once the box found it.
    pub fn board(&self) -> Option<&Board> {
        self.board.as_ref()
    }

    /// The last statistics from the box.
    pub fn stats(&self) -> Option<&Stats> {
        self.stats.as_ref()
    }

    /// The last log line from the box.
    pub fn last_log(&self) -> Option<&Log> {
        self.last_log.as_ref()
    }

    /// Frames taken so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Frames missing from the sequence numbers so far (dropped by the box or the link).
    pub fn seq_gaps(&self) -> u64 {
        self.seq_gaps
    }

    /// Processing time the last Frame reported (us).
    pub fn last_processing_us(&self) -> u32 {
        self.last_processing_us
    }

    /// Capture timestamp of the last Frame (us, box clock).
    pub fn last_capture_us(&self) -> u64 {
        self.last_capture_us
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use trax_wire::{Frame, PlanarPose, TagEntry};

    fn entry(id: u8, track: u8, state: trax_wire::TagState, p: Option<[f32; 3]>) -> TagEntry {
        TagEntry {
            id,
            track,
            state,
            planar: p.and_then(|p| PlanarPose::from_mm_deg(p[0], p[1], p[2])),
            camera: None,
            quality: 200,
            cover: None,
        }
    }

    fn frame(seq: u32, tags: &[TagEntry]) -> Msg {
        let mut v = trax_wire::heapless::Vec::new();
        for t in tags {
            let _ = v.push(*t);
        }
        Msg::Frame(Frame {
            seq,
            capture_us: u64::from(seq) * 33_333,
            processing_us: 12_000,
            tags: v,
        })
    }

    #[test]
    fn frame_tags_become_game_inputs_in_board_mm() {
        let mut m = TableModel::new();
        let f = frame(
            0,
            &[
                entry(4, 1, trax_wire::TagState::Seen, Some([125.3, 80.0, -45.5])),
                entry(5, 2, trax_wire::TagState::Seen, None),
            ],
        );
        assert_eq!(m.apply(&f), Applied::Frame);
        let inputs = m.inputs();
        // The tag without a board pose (no table frame yet) is not a game input.
        assert_eq!(inputs.len(), 1);
        let t = inputs[0];
        assert_eq!((t.id, t.track, t.state), (4, 1, TagState::Seen));
        assert!((t.x_mm - 125.3).abs() < 0.051 && (t.y_mm - 80.0).abs() < 0.051);
        assert!((t.theta_deg + 45.5).abs() < 0.006);
        assert_eq!(m.tags().len(), 2);
    }

    #[test]
    fn occluded_tag_without_pose_keeps_its_last_pose() {
        let mut m = TableModel::new();
        m.apply(&frame(
            0,
            &[entry(
                7,
                3,
                trax_wire::TagState::Seen,
                Some([50.0, 60.0, 90.0]),
            )],
        ));
        m.apply(&frame(
            1,
            &[entry(7, 3, trax_wire::TagState::Occluded, None)],
        ));
        let t = m.tags()[0];
        assert_eq!(t.state, TagState::Occluded);
        assert!(t.remembered);
        let p = t.planar.unwrap();
        assert!((p[0] - 50.0).abs() < 0.051 && (p[1] - 60.0).abs() < 0.051);
        assert_eq!(m.inputs()[0].state, TagState::Occluded);
        // Once the box stops reporting it, it is gone and its memory too.
        m.apply(&frame(2, &[]));
        assert!(m.inputs().is_empty());
        m.apply(&frame(
            3,
            &[entry(7, 3, trax_wire::TagState::Occluded, None)],
        ));
        assert!(
            m.inputs().is_empty(),
            "a reused track number must not inherit a pose"
        );
    }

    #[test]
    fn in_hand_tags_keep_their_last_pose_flagged_and_covers_are_kept_per_tag() {
        let mut m = TableModel::new();
        let mut part = entry(4, 2, trax_wire::TagState::Seen, Some([120.0, 60.0, 10.0]));
        part.cover = trax_wire::Cover::new(0b1000, 55);
        m.apply(&frame(
            0,
            &[
                entry(7, 3, trax_wire::TagState::Seen, Some([50.0, 60.0, 90.0])),
                part,
            ],
        ));
        let t = m.tags();
        assert!(t[0].measured_in_full() && !t[1].measured_in_full());
        assert_eq!(
            t[1].cover.map(|c| (c.hidden_corners, c.outline_seen)),
            Some((0b1000, 55))
        );
        // Gone while moving: the box sends it in hand with its last pose.
        m.apply(&frame(
            1,
            &[
                entry(7, 3, trax_wire::TagState::InHand, Some([50.0, 60.0, 90.0])),
                entry(4, 2, trax_wire::TagState::Seen, Some([120.0, 60.0, 10.0])),
            ],
        ));
        let t = m.tags()[0];
        assert_eq!((t.state, t.remembered), (TagState::InHand, false));
        let input = m.inputs()[0];
        assert_eq!(input.state, TagState::InHand);
        assert!(!input.state.in_view() && input.state.remembered());
        assert!((input.x_mm - 50.0).abs() < 0.051);
        // The second tag is seen in full now: its cover is gone.
        assert!(m.tags()[1].measured_in_full());
    }

    #[test]
    fn board_message_gives_corners_and_lifted_tags_map_through_it() {
        let mut m = TableModel::new();
        // Camera 500 mm above the board origin looking straight down: board x = camera x,
        // board y = camera y, board z (into the table) = camera z.
        let b = Board {
            camera_from_board: CameraPose::from_rotvec_mm([0.0, 0.0, 0.0], [-100.0, -50.0, 500.0])
                .unwrap(),
            corners: [[0, 0], [4200, 0], [4200, 3000], [0, 3000]],
        };
        assert_eq!(m.apply(&Msg::Board(b)), Applied::Board);
        let c = m.board_corners().unwrap();
        assert_eq!(c.upper_right, Vec2::new(420.0, 0.0));
        assert_eq!(c.lower_left, Vec2::new(0.0, 300.0));
        // A lifted tag 40 mm above board point (200, 100), turned 30 degrees about the view axis.
        let rot = [0.0, 0.0, 30f32.to_radians()];
        let mut e = entry(9, 5, trax_wire::TagState::Lifted, None);
        e.camera = CameraPose::from_rotvec_mm(rot, [100.0, 50.0, 460.0]);
        m.apply(&frame(0, &[e]));
        let t = m.inputs()[0];
        assert_eq!(t.state, TagState::Lifted);
        assert!(
            (t.x_mm - 200.0).abs() < 0.2 && (t.y_mm - 100.0).abs() < 0.2,
            "{t:?}"
        );
        assert!((t.theta_deg - 30.0).abs() < 0.05, "{t:?}");
        let input = m.tick_input(&[], link::LinkState::Stale);
        assert_eq!(input.link, LinkState::Stale);
        assert!(input.board.is_some());
    }

    #[test]
    fn sequence_gaps_and_stats_are_counted() {
        let mut m = TableModel::new();
        m.apply(&frame(10, &[]));
        m.apply(&frame(11, &[]));
        m.apply(&frame(15, &[]));
        assert_eq!((m.frames(), m.seq_gaps()), (3, 3));
        let s = Stats {
            fps_centi: 2997,
            frames_dropped: 1,
            link_errors: 0,
            processing_us: 9000,
            latency_us: 15000,
            frames_tags_limit: 0,
            frames_contours_limit: 0,
            frames_points_limit: 0,
            tags_untracked: 0,
            tags_unsent: 0,
            previews_dropped: 0,
            previews_abandoned: 0,
        };
        assert_eq!(m.apply(&Msg::Stats(s)), Applied::Stats);
        assert_eq!(m.stats().unwrap().fps_centi, 2997);
        assert_eq!(m.apply(&Msg::Pong(3)), Applied::Other);
    }

    #[test]
    fn link_states_map_to_the_game() {
        assert_eq!(
            game_link_state(link::LinkState::Connected),
            LinkState::Connected
        );
        assert_eq!(game_link_state(link::LinkState::Stale), LinkState::Stale);
        assert_eq!(
            game_link_state(link::LinkState::Reconnecting),
            LinkState::Disconnected
        );
        assert_eq!(
            game_link_state(link::LinkState::Ended),
            LinkState::Disconnected
        );
    }
}
