//! Connections between pieces: the current connector poses in, joins made and broken out.
//!
//! Tracks look for neighbours on every tick (the thesis found that searching only after a
//! move was unreliable). A join needs the two connectors close and facing each other; once
//! made it lasts until they are clearly apart (larger break thresholds), so pose noise on
//! resting tracks can never break it.

use super::config::GameConfig;
use super::events::Event;
use super::geom::{angle_diff_deg, Vec2};
use super::track::{ConnectorRef, Piece};

/// Distance (mm) and facing error (degrees, 0 = exactly facing) of two connectors.
pub fn mismatch(pos_a: Vec2, dir_a: Vec2, pos_b: Vec2, dir_b: Vec2) -> (f32, f32) {
    let d = pos_a.distance(pos_b);
    let angle = angle_diff_deg(dir_a.angle_deg(), (-dir_b).angle_deg());
    (d, angle)
}

/// Whether two free connectors join by the game's rule: closer than
/// [`GameConfig::join_distance_mm`] and facing each other within
/// [`GameConfig::join_angle_deg`]. [`update`] makes every join by it; the black-box judge
/// asks it of the true poses.
pub fn joins(cfg: &GameConfig, pos_a: Vec2, dir_a: Vec2, pos_b: Vec2, dir_b: Vec2) -> bool {
    let (d, ang) = mismatch(pos_a, dir_a, pos_b, dir_b);
    d < cfg.join_distance_mm && ang < cfg.join_angle_deg
}

fn find(pieces: &[Piece], r: ConnectorRef) -> Option<(usize, usize)> {
    let pi = pieces.binary_search_by_key(&r.piece, |p| p.id).ok()?;
    let ci = pieces[pi]
        .connectors
        .iter()
        .position(|c| c.edge == r.edge)?;
    Some((pi, ci))
}

/// Breaks joins that moved clearly apart or lost a piece, then makes new ones.
/// `pieces` must be sorted by id.
pub fn update(pieces: &mut [Piece], cfg: &GameConfig, events: &mut Vec<Event>) {
    // Break first, so that a connector freed this tick can join again in the same tick.
    for pi in 0..pieces.len() {
        for ci in 0..pieces[pi].connectors.len() {
            let Some(other) = pieces[pi].connectors[ci].joined else {
                continue;
            };
            let me = ConnectorRef {
                piece: pieces[pi].id,
                edge: pieces[pi].connectors[ci].edge,
            };
            let keep = match find(pieces, other) {
                Some((pj, cj)) => {
                    let (a, b) = (&pieces[pi], &pieces[pj]);
                    let (ca, cb) = (&a.connectors[ci], &b.connectors[cj]);
                    let (d, ang) = mismatch(ca.pos, ca.dir, cb.pos, cb.dir);
                    cb.joined == Some(me)
                        && a.joinable()
                        && b.joinable()
                        && d <= cfg.break_distance_mm
                        && ang <= cfg.break_angle_deg
                }
                None => false,
            };
            if keep {
                continue;
            }
            pieces[pi].connectors[ci].joined = None;
            if let Some((pj, cj)) = find(pieces, other) {
                if pieces[pj].connectors[cj].joined == Some(me) {
                    pieces[pj].connectors[cj].joined = None;
                }
            }
            // Each broken pair is reported once, from its smaller side or its surviving side.
            events.push(Event::Unjoined {
                a: me.min(other),
                b: me.max(other),
            });
        }
    }

    let mut free: Vec<(ConnectorRef, Vec2, Vec2)> = Vec::new();
    for p in pieces.iter().filter(|p| p.joinable()) {
        for c in p.connectors.iter().filter(|c| c.joined.is_none()) {
            let r = ConnectorRef {
                piece: p.id,
                edge: c.edge,
            };
            free.push((r, c.pos, c.dir));
        }
    }
    let mut candidates: Vec<(f32, ConnectorRef, ConnectorRef)> = Vec::new();
    for (i, a) in free.iter().enumerate() {
        for b in &free[i + 1..] {
            if a.0.piece == b.0.piece {
                continue;
            }
            if joins(cfg, a.1, a.2, b.1, b.2) {
                candidates.push((a.1.distance(b.1), a.0, b.0));
            }
        }
    }
    // Closest pairs first; ties broken by identity so that the outcome is deterministic.
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)).then(x.2.cmp(&y.2)));
    for (_, a, b) in candidates {
        let (Some((pa, ca)), Some((pb, cb))) = (find(pieces, a), find(pieces, b)) else {
            continue;
        };
        if pieces[pa].connectors[ca].joined.is_some() || pieces[pb].connectors[cb].joined.is_some()
        {
            continue;
        }
        pieces[pa].connectors[ca].joined = Some(b);
        pieces[pb].connectors[cb].joined = Some(a);
        events.push(Event::Joined { a, b });
    }
}
