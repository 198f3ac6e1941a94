//! Track pieces: a tag's pose and dealt type in, connectors and path segments out.
//!
//! A track tile is one tag size square with the tag at its centre. In the tile's local
//! frame (u along the tag's +x axis, v turned +90 degrees from it, toward board +y at
//! theta 0) the four edge midpoints are the only places a connector can be: edge k sits at
//! half a tile along the direction k * 90 degrees. A path joins two edges: a straight line
//! through the centre for opposite edges, a quarter circle of radius half a tile centred on
//! the shared tile corner for adjacent edges (so a turn's true length is pi * S / 4).

use super::geom::{Pose, Vec2};
use super::TagKey;

/// Edge index of a tile: 0 = +u, 1 = +v, 2 = -u, 3 = -v (local frame).
pub type Edge = u8;

/// The type of a piece on the board: the kinds a profile deals
/// ([`board_config::TrackKind`], converted with `From`) and the station.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum TrackKind {
    /// Two connectors on opposite edges (0 and 2). Scores 100.
    Straight,
    /// A quarter circle between two adjacent edges (0 and 1). Scores 200.
    Turn,
    /// Two straight paths that cross (0-2 and 1-3); the train goes straight through. Scores 50.
    Crossing,
    /// Four connectors; on entry the train is sent left, straight on or right (never back)
    /// at random. Scores 500.
    Random,
    /// The station the train starts from: one connector (edge 0) facing the middle of the
    /// board; the train starts at the tile centre heading for it. Scores nothing.
    Station,
}

impl From<board_config::TrackKind> for TrackKind {
    fn from(k: board_config::TrackKind) -> Self {
        match k {
            board_config::TrackKind::Straight => TrackKind::Straight,
            board_config::TrackKind::Turn => TrackKind::Turn,
            board_config::TrackKind::Crossing => TrackKind::Crossing,
            board_config::TrackKind::Random => TrackKind::Random,
        }
    }
}

/// Where the train leaves a random track, relative to where it came in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Exit {
    /// Turned toward -90 degrees of the heading (anticlockwise when y is drawn downward).
    Left,
    /// Straight on.
    Straight,
    /// Turned toward +90 degrees of the heading (clockwise when y is drawn downward).
    Right,
}

impl TrackKind {
    /// Points for crossing one piece of this kind (thesis values).
    pub fn score(self) -> u32 {
        match self {
            TrackKind::Crossing => 50,
            TrackKind::Straight => 100,
            TrackKind::Turn => 200,
            TrackKind::Random => 500,
            TrackKind::Station => 0,
        }
    }

    /// The edges that carry a connector.
    pub fn edges(self) -> &'static [Edge] {
        match self {
            TrackKind::Straight => &[0, 2],
            TrackKind::Turn => &[0, 1],
            TrackKind::Crossing | TrackKind::Random => &[0, 1, 2, 3],
            TrackKind::Station => &[0],
        }
    }

    /// The fixed exit for a train entering through `entry`, or None when the entry has no
    /// connector (or, for a random track, when the exit is chosen at random).
    pub fn fixed_exit(self, entry: Edge) -> Option<Edge> {
        match (self, entry) {
            (TrackKind::Straight, 0) => Some(2),
            (TrackKind::Straight, 2) => Some(0),
            (TrackKind::Turn, 0) => Some(1),
            (TrackKind::Turn, 1) => Some(0),
            (TrackKind::Crossing, e) if e < 4 => Some((e + 2) % 4),
            (TrackKind::Station, 2) => Some(0),
            _ => None,
        }
    }
}

/// The exit edge for `exit` when a train enters a four-sided tile through `entry`.
pub fn exit_edge(entry: Edge, exit: Exit) -> Edge {
    match exit {
        Exit::Straight => (entry + 2) % 4,
        // The heading is the direction of edge entry+2; turning by +90 degrees is edge entry+3.
        Exit::Right => (entry + 3) % 4,
        Exit::Left => (entry + 1) % 4,
    }
}

/// The local unit direction of `edge`.
pub fn edge_dir(edge: Edge) -> Vec2 {
    match edge % 4 {
        0 => Vec2::new(1.0, 0.0),
        1 => Vec2::new(0.0, 1.0),
        2 => Vec2::new(-1.0, 0.0),
        _ => Vec2::new(0.0, -1.0),
    }
}

/// One path across a tile from an entry edge to an exit edge, in the local frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Edge the train comes in through.
    pub entry: Edge,
    /// Edge the train leaves through.
    pub exit: Edge,
    /// Tile side in mm.
    pub tile_mm: f32,
}

impl Segment {
    /// The path from `entry` to `exit` on a tile of side `tile_mm`.
    pub fn new(entry: Edge, exit: Edge, tile_mm: f32) -> Self {
        Self {
            entry: entry % 4,
            exit: exit % 4,
            tile_mm,
        }
    }

    fn is_arc(&self) -> bool {
        (self.entry + 2) % 4 != self.exit
    }

    /// True length in mm: one tile for a straight path, a quarter circle for a turn.
    pub fn length(&self) -> f32 {
        if self.is_arc() {
            core::f32::consts::FRAC_PI_2 * self.tile_mm / 2.0
        } else {
            self.tile_mm
        }
    }

    /// Local point and unit heading at distance `s` (clamped to the path) from the entry.
    pub fn at(&self, s: f32) -> (Vec2, Vec2) {
        let r = self.tile_mm / 2.0;
        let (da, db) = (edge_dir(self.entry), edge_dir(self.exit));
        let s = s.clamp(0.0, self.length());
        if !self.is_arc() {
            let pa = da * r;
            let heading = -da;
            return (pa + heading * s, heading);
        }
        // Centre on the shared corner; the radius to the entry point is -db, to the exit -da.
        let centre = (da + db) * r;
        let start = (-db).angle_deg().to_radians();
        let sign = db.cross(da).signum();
        let phi = start + sign * s / r;
        let radial = Vec2::new(phi.cos(), phi.sin());
        let heading = Vec2::new(-phi.sin(), phi.cos()) * sign;
        (centre + radial * r, heading)
    }
}

/// How the box currently sees a piece's tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Presence {
    /// In view now.
    Seen,
    /// Covered (the box reports it occluded): kept at its last pose, drawn as a ghost,
    /// still joined and usable by the train.
    Ghost,
    /// Off the table: it joins nothing; a train on it is carried and waits.
    Lifted,
    /// The train's piece, gone from the input: kept for `carry_timeout_s` in case it is
    /// laid again; it joins nothing.
    Missing,
}

/// Which piece: the station or a physical track tag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PieceId {
    /// The station.
    Station,
    /// A track tag, named by its ID and the box's track number.
    Tag(TagKey),
}

/// A connector of a piece: where it is on the board and what it is joined to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Connector {
    /// Which edge of the tile.
    pub edge: Edge,
    /// Edge midpoint in board mm.
    pub pos: Vec2,
    /// Outward unit direction in board coordinates.
    pub dir: Vec2,
    /// The connector it is joined to, if any.
    pub joined: Option<ConnectorRef>,
}

/// A connector named by its piece and edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct ConnectorRef {
    /// The piece.
    pub piece: PieceId,
    /// The edge.
    pub edge: Edge,
}

/// A track piece on the table (or the station).
#[derive(Clone, Debug, PartialEq)]
pub struct Piece {
    /// Which piece.
    pub id: PieceId,
    /// Its dealt type.
    pub kind: TrackKind,
    /// Tag centre and orientation in board mm / degrees.
    pub pose: Pose,
    /// How the box sees it.
    pub presence: Presence,
    /// Its connectors, in edge order, positions up to date for this tick.
    pub connectors: Vec<Connector>,
    /// For a random track the train is on: (entry, exit), rolled as the train entered and
    /// shown from then on. None before the train enters and after it has left (each visit
    /// rolls again); turning the piece changes nothing.
    pub random_choice: Option<(Edge, Edge)>,
}

impl Piece {
    /// A piece of `kind` at `pose` on tiles of `tile_mm`, with no joins.
    pub fn new(id: PieceId, kind: TrackKind, pose: Pose, tile_mm: f32) -> Self {
        let mut p = Self {
            id,
            kind,
            pose,
            presence: Presence::Seen,
            connectors: kind
                .edges()
                .iter()
                .map(|&edge| Connector {
                    edge,
                    pos: pose.pos,
                    dir: Vec2::new(1.0, 0.0),
                    joined: None,
                })
                .collect(),
            random_choice: None,
        };
        p.place(pose, tile_mm);
        p
    }

    /// Moves the piece to `pose` and updates its connector positions.
    pub fn place(&mut self, pose: Pose, tile_mm: f32) {
        self.pose = pose;
        for c in &mut self.connectors {
            let d = edge_dir(c.edge);
            c.pos = pose.apply(d * (tile_mm / 2.0));
            c.dir = pose.apply_dir(d);
        }
    }

    /// True while it is drawn as a ghost: its tag is covered, the track still works.
    pub fn is_ghost(&self) -> bool {
        self.presence == Presence::Ghost
    }

    /// True when its connectors may join others (seen or ghost).
    pub fn joinable(&self) -> bool {
        matches!(self.presence, Presence::Seen | Presence::Ghost)
    }

    /// The connector on `edge`, if the piece has one there.
    pub fn connector(&self, edge: Edge) -> Option<&Connector> {
        self.connectors.iter().find(|c| c.edge == edge)
    }

    /// Board point and heading at distance `s` along `seg` on this piece.
    pub fn point_on(&self, seg: &Segment, s: f32) -> (Vec2, Vec2) {
        let (p, h) = seg.at(s);
        (self.pose.apply(p), self.pose.apply_dir(h))
    }
}
