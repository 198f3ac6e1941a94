//! What of each tag is hidden, computed from the shapes (not from pixels), and the
//! single-frame partial-cover scenes the tracker's cover evaluation draws.
//!
//! [`tag_cover`] samples points of the tag's printed face (its four corners, its outer
//! outline, every data cell including its edges, the slot, the outer and the paper squares)
//! and asks for each whether a hand, an [`Occluder`] or a nearer tag lies between it and the
//! camera. Points outside the image are not "hidden": [`crate::TagTruth::visible`] covers
//! that.

use crate::domain::Domain;
use crate::occluder::{skin_albedo, Capsule, Cover, Finger, Occluder, Pen};
use crate::render::segment_hits_paper;
use crate::rng::{mix, Rng};
use crate::scene::{Scenario, Scene, TagPlacement};
use crate::tag::{PAPER_HALF_FRACTION, SPEC_SIZE_MM};
use crate::SimError;
use trax_model::tag::{
    CELL_MM, DATA_HALF_MM, OUTER_HALF_MM, SLOT_HALF_LENGTH_MM, SLOT_INNER_Y_MM, SLOT_OUTER_Y_MM,
};

/// Sample points along each side of the outer square.
pub const SIDE_SAMPLES: usize = 64;

/// What of one tag is hidden from the camera (by hands, occluders or nearer tags).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct TagCover {
    /// Bit `k` set: outer-square corner `k` is hidden (docs/tag-spec.md order: 0 top-left,
    /// 1 top-right, 2 bottom-right, 3 bottom-left; "top" is the slot side).
    pub corners: u8,
    /// Share of each outer side hidden (side `k` runs from corner `k` to corner `k + 1`:
    /// top, right, bottom, left), on [`SIDE_SAMPLES`] points each.
    pub sides: [f64; 4],
    /// Share of the whole outer outline hidden (the mean of `sides`).
    pub border: f64,
    /// Bit `b = 3 row + col` set: data cell `b` is at least partly hidden (6 x 6 points over
    /// the cell, its edges included).
    pub cells: u16,
    /// The orientation slot is at least partly hidden (10 x 3 points, edges included).
    pub slot: bool,
    /// Share of the outer square's area hidden (20 x 20 points).
    pub outer: f64,
    /// Share of the paper square's area (outer square and quiet zone) hidden (24 x 24 points).
    pub paper: f64,
}

impl TagCover {
    /// Hidden corners.
    pub fn hidden_corners(&self) -> u32 {
        self.corners.count_ones()
    }

    /// Whether any data cell or the slot is at least partly hidden.
    pub fn code_hidden(&self) -> bool {
        self.cells != 0 || self.slot
    }

    /// Whether nothing of the paper square is hidden.
    pub fn is_clear(&self) -> bool {
        self.paper == 0.0 && self.corners == 0 && self.border == 0.0 && !self.code_hidden()
    }
}

/// Whether something between the camera and a point of the scene hides it.
struct Hiders<'a> {
    scene: &'a Scene,
    camera: [f64; 3],
    capsules: Vec<Capsule>,
    covers: Vec<Cover>,
}

impl<'a> Hiders<'a> {
    fn new(scene: &'a Scene) -> Hiders<'a> {
        let mut capsules = Vec::new();
        let mut covers = Vec::new();
        for o in &scene.occluders {
            match o {
                Occluder::Cover(c) => covers.push(*c),
                _ => capsules.extend(o.capsules()),
            }
        }
        Hiders {
            scene,
            camera: scene.placement.center(),
            capsules,
            covers,
        }
    }

    fn hides(&self, p: [f64; 3], skip_tag: usize) -> bool {
        let c = self.camera;
        self.scene.hand_hides(p)
            || self.capsules.iter().any(|k| k.hit_by(p, c))
            || self.covers.iter().any(|k| Occluder::Cover(*k).hides(c, p))
            || self
                .scene
                .tags
                .iter()
                .enumerate()
                .any(|(j, o)| j != skip_tag && segment_hits_paper(c, p, o))
    }
}

/// The cover truth of tag `index` of `scene` (see [`TagCover`]); `None` if there is no such
/// tag.
pub fn tag_cover(scene: &Scene, index: usize) -> Option<TagCover> {
    let t = scene.tags.get(index)?;
    Some(cover_with(&Hiders::new(scene), t, index))
}

/// The cover truth of every tag of `scene`, in scene order.
pub fn cover_truth(scene: &Scene) -> Vec<TagCover> {
    let hiders = Hiders::new(scene);
    scene
        .tags
        .iter()
        .enumerate()
        .map(|(i, t)| cover_with(&hiders, t, i))
        .collect()
}

fn cover_with(hiders: &Hiders<'_>, t: &TagPlacement, index: usize) -> TagCover {
    let k = t.size_mm / SPEC_SIZE_MM;
    let hidden = |u: f64, v: f64| hiders.hides(t.to_world([u * k, v * k, 0.0]), index);
    let h = OUTER_HALF_MM as f64;
    let corners_at = [[-h, h], [h, h], [h, -h], [-h, -h]];
    let mut out = TagCover::default();
    for (i, c) in corners_at.iter().enumerate() {
        if hidden(c[0], c[1]) {
            out.corners |= 1 << i;
        }
        let d = corners_at[(i + 1) % 4];
        let n = (0..SIDE_SAMPLES)
            .filter(|&j| {
                let f = (j as f64 + 0.5) / SIDE_SAMPLES as f64;
                hidden(c[0] + f * (d[0] - c[0]), c[1] + f * (d[1] - c[1]))
            })
            .count();
        out.sides[i] = n as f64 / SIDE_SAMPLES as f64;
    }
    out.border = out.sides.iter().sum::<f64>() / 4.0;
    let (dh, cell) = (DATA_HALF_MM as f64, CELL_MM as f64);
    for r in 0..3 {
        for c in 0..3 {
            let (x0, y1) = (-dh + cell * c as f64, dh - cell * r as f64);
            let any = (0..36).any(|s| {
                let (i, j) = (s % 6, s / 6);
                hidden(x0 + cell * i as f64 / 5.0, y1 - cell * j as f64 / 5.0)
            });
            if any {
                out.cells |= 1 << (3 * r + c);
            }
        }
    }
    let (sl, s0, s1) = (
        SLOT_HALF_LENGTH_MM as f64,
        SLOT_INNER_Y_MM as f64,
        SLOT_OUTER_Y_MM as f64,
    );
    out.slot = (0..30).any(|s| {
        let (i, j) = (s % 10, s / 10);
        hidden(
            -sl + 2.0 * sl * i as f64 / 9.0,
            s0 + (s1 - s0) * j as f64 / 2.0,
        )
    });
    let share = |half: f64, n: usize| {
        let hits = (0..n * n)
            .filter(|s| {
                let (i, j) = (s % n, s / n);
                let f = |q: usize| -half + 2.0 * half * (q as f64 + 0.5) / n as f64;
                hidden(f(i), f(j))
            })
            .count();
        hits as f64 / (n * n) as f64
    };
    out.outer = share(h, 20);
    out.paper = share(PAPER_HALF_FRACTION * SPEC_SIZE_MM, 24);
    out
}

/// What the partial-cover set meant to do to a tag; the truth ([`tag_cover`]) is what
/// counts, this is for reading the frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CoverPlan {
    /// Left uncovered.
    Clear,
    /// One corner hidden, cells and slot visible, 3-15 % of the paper covered.
    Corner,
    /// Two corners of one side hidden, cells and slot visible, 3-15 % of the paper covered.
    TwoCorners,
    /// A stretch of one side hidden, no corner, cells and slot visible, 3-15 % of the paper.
    EdgeStretch,
    /// Some data cell or the slot partly hidden (at most half of the paper covered).
    Cells,
}

/// Which kind of occluder a planned cover uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OccluderKind {
    /// A fingertip with its hand and forearm.
    Finger,
    /// A pen.
    Pen,
    /// Another card's edge.
    Card,
}

/// One frame of the partial-cover set: the scene and, per tag, what was planned.
#[derive(Debug, Clone, PartialEq)]
pub struct CoverScene {
    /// The scene, occluders included.
    pub scene: Scene,
    /// Per tag (scene order): the plan that was placed ([`CoverPlan::Clear`] when no pose
    /// fitted) and, for a covered tag, the kind and index of its occluder in
    /// `scene.occluders`.
    pub plans: Vec<(CoverPlan, Option<(OccluderKind, usize)>)>,
}

/// A frame of the partial-cover set: a [`Domain::scene`] of 8 to 16 tags drawn from `seed`,
/// then, per tag, a plan (about 40 % clear, 20 % one corner, 10 % two corners, 17 % an edge
/// stretch, 13 % cells partly hidden) carried out by a finger, a pen or a card's edge whose
/// pose is drawn until the tag's [`tag_cover`] meets the plan and no other tag's paper is
/// touched (up to 60 tries; a tag that fits none stays clear). The same arguments give the
/// same scene.
pub fn partial_cover_scene(
    domain: &Domain,
    seed: u64,
    scenario: Scenario,
    width: usize,
    height: usize,
) -> Result<CoverScene, SimError> {
    let mut rng = Rng::new(mix(seed ^ 0xc0_7e25));
    let n_tags = 8 + (rng.next_u64() % 9) as usize;
    let mut scene = domain.scene(seed, scenario, n_tags, width, height)?;
    let mut plans = Vec::with_capacity(scene.tags.len());
    for i in 0..scene.tags.len() {
        let u = rng.f64();
        let plan = match u {
            _ if u < 0.40 => CoverPlan::Clear,
            _ if u < 0.60 => CoverPlan::Corner,
            _ if u < 0.70 => CoverPlan::TwoCorners,
            _ if u < 0.87 => CoverPlan::EdgeStretch,
            _ => CoverPlan::Cells,
        };
        if plan == CoverPlan::Clear {
            plans.push((plan, None));
            continue;
        }
        let v = rng.f64();
        let kind = if plan == CoverPlan::TwoCorners {
            match v {
                _ if v < 0.5 => OccluderKind::Card,
                _ if v < 0.8 => OccluderKind::Pen,
                _ => OccluderKind::Finger,
            }
        } else {
            match v {
                _ if v < 0.4 => OccluderKind::Finger,
                _ if v < 0.7 => OccluderKind::Pen,
                _ => OccluderKind::Card,
            }
        };
        let mut placed = None;
        for _ in 0..60 {
            let occ = draw_cover(&mut rng, &scene.tags[i], plan, kind);
            if occ.validate().is_err() || touches_others(&scene, &occ, i) {
                continue;
            }
            scene.occluders.push(occ);
            let ok = tag_cover(&scene, i).is_some_and(|c| meets(plan, &c));
            if ok {
                placed = Some(scene.occluders.len() - 1);
                break;
            }
            scene.occluders.pop();
        }
        match placed {
            Some(k) => plans.push((plan, Some((kind, k)))),
            None => plans.push((CoverPlan::Clear, None)),
        }
    }
    Ok(CoverScene { scene, plans })
}

/// Whether a tag's cover truth is what `plan` asks for.
pub fn meets(plan: CoverPlan, c: &TagCover) -> bool {
    let share = (0.03..=0.15).contains(&c.paper);
    match plan {
        CoverPlan::Clear => c.is_clear(),
        CoverPlan::Corner => c.hidden_corners() == 1 && !c.code_hidden() && share,
        CoverPlan::TwoCorners => {
            // Two corners of one side: bits k and k + 1 (mod 4).
            let adjacent = [0b0011u8, 0b0110, 0b1100, 0b1001].contains(&c.corners);
            adjacent && !c.code_hidden() && share
        }
        CoverPlan::EdgeStretch => c.corners == 0 && c.border > 0.0 && !c.code_hidden() && share,
        CoverPlan::Cells => c.code_hidden() && c.paper <= 0.5,
    }
}

/// Whether `occ` hides any point of the paper of a tag other than `skip`.
fn touches_others(scene: &Scene, occ: &Occluder, skip: usize) -> bool {
    let c = scene.placement.center();
    scene.tags.iter().enumerate().any(|(j, t)| {
        if j == skip {
            return false;
        }
        let half = PAPER_HALF_FRACTION * t.size_mm;
        const N: usize = 13;
        (0..N * N).any(|s| {
            let f = |q: usize| -half + 2.0 * half * q as f64 / (N - 1) as f64;
            occ.hides(c, t.to_world([f(s % N), f(s / N), 0.0]))
        })
    })
}

fn unit(deg: f64) -> [f64; 2] {
    let (s, c) = deg.to_radians().sin_cos();
    [c, s]
}

fn deg(v: [f64; 2]) -> f64 {
    v[1].atan2(v[0]).to_degrees()
}

/// Draws one occluder pose for `plan` on tag `t` (tag-frame geometry, then placed).
fn draw_cover(rng: &mut Rng, t: &TagPlacement, plan: CoverPlan, kind: OccluderKind) -> Occluder {
    let k = t.size_mm / SPEC_SIZE_MM;
    let h = OUTER_HALF_MM as f64 * k;
    let world = |p: [f64; 2]| {
        let w = t.to_world([p[0], p[1], 0.0]);
        [w[0], w[1]]
    };
    let wdeg = |local_deg: f64| local_deg + t.theta_deg;
    let add = |a: [f64; 2], d: [f64; 2], s: f64| [a[0] + d[0] * s, a[1] + d[1] * s];
    // Corner i (tag-spec order) and its outward diagonal; side s's outward normal, its first
    // corner and its direction.
    let corner = rng.next_u64() as usize % 4;
    let diag = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]][corner];
    let cpt = [diag[0] * h, diag[1] * h];
    let diag = [diag[0] / 2f64.sqrt(), diag[1] / 2f64.sqrt()];
    let side = rng.next_u64() as usize % 4;
    let normal = [[0.0, 1.0], [1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]][side];
    let first = [[-h, h], [h, h], [h, -h], [-h, -h]][side];
    let along = [[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0], [0.0, 1.0]][side];
    let mid = [normal[0] * h, normal[1] * h];
    let finger = |rng: &mut Rng, tip: [f64; 2], local_deg: f64| {
        let mut f = Finger::new(world(tip), wdeg(local_deg));
        f.width_mm = rng.range(15.0, 20.0);
        f.length_mm = rng.range(65.0, 85.0);
        f.pitch_deg = rng.range(15.0, 40.0);
        f.albedo = skin_albedo(rng.f64());
        Occluder::Finger(f)
    };
    let pen = |rng: &mut Rng, center: [f64; 2], local_deg: f64| {
        let mut p = Pen::new(world(center), wdeg(local_deg));
        p.radius_mm = rng.range(3.5, 5.5);
        p.length_mm = rng.range(120.0, 160.0);
        p.albedo = if rng.f64() < 0.5 {
            rng.range(0.04, 0.08)
        } else {
            rng.range(0.1, 0.3)
        };
        Occluder::Pen(p)
    };
    let card = |rng: &mut Rng, edge: [f64; 2], advance_local: f64| {
        let size = [rng.range(55.0, 95.0), rng.range(55.0, 90.0)];
        let mut c = Cover::edge_at(world(edge), wdeg(advance_local), size);
        // Slide the card along its edge a little.
        let shift = unit(c.angle_deg);
        let s = rng.range(-0.15, 0.15) * size[0];
        c.center_mm = add(c.center_mm, shift, s);
        c.albedo = rng.range(0.72, 0.88);
        c.height_mm = rng.range(0.2, 0.8);
        Occluder::Cover(c)
    };
    let inward = [-normal[0], -normal[1]];
    match (plan, kind) {
        (CoverPlan::Corner, OccluderKind::Finger) => {
            let tip = add(
                add(cpt, diag, rng.range(-3.0, 3.0) * k),
                [-diag[1], diag[0]],
                rng.range(-2.0, 2.0) * k,
            );
            {
                let a = deg([-diag[0], -diag[1]]) + rng.range(-40.0, 40.0);
                finger(rng, tip, a)
            }
        }
        (CoverPlan::Corner, OccluderKind::Pen) => {
            let on = add(cpt, diag, -rng.range(-1.0, 5.0) * k);
            let a = deg(diag) + 90.0 + rng.range(-30.0, 30.0);
            let c = add(on, unit(a), rng.range(-40.0, 40.0));
            pen(rng, c, a)
        }
        (CoverPlan::Corner, OccluderKind::Card) => {
            let edge = add(cpt, diag, -rng.range(2.0, 9.0) * k);
            {
                let a = deg([-diag[0], -diag[1]]) + rng.range(-25.0, 25.0);
                card(rng, edge, a)
            }
        }
        (CoverPlan::TwoCorners, OccluderKind::Card) => {
            let edge = add(mid, normal, -rng.range(1.0, 5.0) * k);
            {
                let a = deg(inward) + rng.range(-6.0, 6.0);
                card(rng, edge, a)
            }
        }
        (CoverPlan::TwoCorners, OccluderKind::Pen) => {
            let on = add(mid, normal, -rng.range(-1.0, 4.0) * k);
            let c = add(on, along, rng.range(-30.0, 30.0));
            {
                let a = deg(along) + rng.range(-6.0, 6.0);
                pen(rng, c, a)
            }
        }
        (CoverPlan::TwoCorners, _) => {
            // A finger laid along the side, its tip just past the side's first corner.
            let tip = add(
                add(first, along, -rng.range(0.0, 5.0) * k),
                normal,
                -rng.range(0.0, 4.0) * k,
            );
            let mut f = {
                let a = deg([-along[0], -along[1]]) + rng.range(-8.0, 8.0);
                finger(rng, tip, a)
            };
            if let Occluder::Finger(f) = &mut f {
                f.pitch_deg = rng.range(10.0, 18.0);
            }
            f
        }
        (CoverPlan::EdgeStretch | CoverPlan::Cells, _) => {
            let q = add(mid, along, rng.range(-0.5, 0.5) * h);
            let deep = plan == CoverPlan::Cells;
            match kind {
                OccluderKind::Finger => {
                    let d = if deep {
                        rng.range(6.0, 16.0)
                    } else {
                        rng.range(-7.0, 1.0)
                    };
                    let tip = add(q, normal, -d * k);
                    {
                        let a = deg(inward) + rng.range(-35.0, 35.0);
                        finger(rng, tip, a)
                    }
                }
                OccluderKind::Pen if deep => {
                    let c = [rng.range(-20.0, 20.0) * k, rng.range(-20.0, 20.0) * k];
                    {
                        let a = rng.range(-180.0, 180.0);
                        pen(rng, c, a)
                    }
                }
                OccluderKind::Pen => {
                    // The pen's inner end pokes over the side.
                    let a = deg(inward) + rng.range(-30.0, 30.0);
                    let end = add(q, normal, -rng.range(0.0, 5.0) * k);
                    let len = rng.range(120.0, 160.0);
                    let mut p = pen(rng, add(end, unit(a), -0.5 * len), a);
                    if let Occluder::Pen(p) = &mut p {
                        p.length_mm = len;
                    }
                    p
                }
                OccluderKind::Card if deep => {
                    let edge = add(mid, normal, -rng.range(11.0, 18.0) * k);
                    {
                        let a = deg(inward) + rng.range(-20.0, 20.0);
                        card(rng, edge, a)
                    }
                }
                OccluderKind::Card => {
                    // A card's corner poking over the side, its two edges about 45 degrees
                    // to it.
                    let tipc = add(q, normal, -rng.range(2.0, 7.0) * k);
                    let j = rng.range(-15.0, 15.0);
                    let e1 = unit(deg(normal) + 45.0 + j);
                    let e2 = unit(deg(normal) - 45.0 + j);
                    let size = [rng.range(55.0, 95.0), rng.range(55.0, 90.0)];
                    let centre = add(add(tipc, e1, 0.5 * size[0]), e2, 0.5 * size[1]);
                    let mut c = Cover::new(world(centre), wdeg(deg(e1)), size);
                    c.albedo = rng.range(0.72, 0.88);
                    c.height_mm = rng.range(0.2, 0.8);
                    Occluder::Cover(c)
                }
            }
        }
        (CoverPlan::Clear, _) => unreachable_clear(),
    }
}

/// The clear plan places nothing; `draw_cover` is never asked for it.
fn unreachable_clear() -> Occluder {
    Occluder::Pen(Pen::new([f64::NAN, f64::NAN], 0.0))
}
