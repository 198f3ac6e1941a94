//! Things players put over a tag besides a flat hand: a fingertip (with the hand and forearm
//! behind it), a pen, and another card's edge.
//!
//! Each is a simple pose on the table turned into solid shapes: capsules (a segment with a
//! radius) for the finger, hand, forearm and pen, a thin flat rectangle for a card. The
//! renderer draws them in the same pass as [`crate::Hand`]s (nearest the table first, with
//! analytic edge coverage); [`Occluder::hides`] says whether one lies between the camera and a
//! point, which the cover truth ([`crate::cover`]) and [`crate::TagTruth::visible`] use.
//! No shadows: the renderer draws none for hands either.

use crate::SimError;

/// Linear reflectance of skin on the Y plane (as [`crate::Hand::new`]).
pub const SKIN_ALBEDO: f64 = 0.42;

/// Skin's luminous reflectance from the darkest complexions (about 0.10, near a dark green
/// ink's 0.08 once a finger's rounded side shades it) to the lightest (about 0.50), for `u`
/// uniform in [0, 1): the players' hands are drawn across that whole range.
pub fn skin_albedo(u: f64) -> f64 {
    SKIN_DARKEST + (SKIN_LIGHTEST - SKIN_DARKEST) * u.clamp(0.0, 1.0)
}

/// The darkest skin [`skin_albedo`] draws.
pub const SKIN_DARKEST: f64 = 0.10;
/// The lightest skin [`skin_albedo`] draws.
pub const SKIN_LIGHTEST: f64 = 0.50;

/// A fingertip pressed on (or hovering over) the table, with the hand and forearm behind it.
///
/// The finger is a capsule of radius `width_mm / 2` from the tip back `length_mm` to the
/// knuckle, rising at `pitch_deg`; the back of the hand (two capsules side by side, about
/// 80 mm across) and the forearm (a 64 mm capsule) continue behind it, rising more gently.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Finger {
    /// Where the finger pad touches: the point under the centre of the rounded tip, table mm.
    /// The tip reaches `width_mm / 2` beyond it along `angle_deg`.
    pub tip_mm: [f64; 2],
    /// Direction the finger points (from the hand toward the tip), degrees from table +x.
    pub angle_deg: f64,
    /// Width of the finger, mm (15-20 for an adult).
    pub width_mm: f64,
    /// Tip to knuckle, mm.
    pub length_mm: f64,
    /// Rise of the finger from the table toward the knuckle, degrees (10..=70).
    pub pitch_deg: f64,
    /// Height of the pad above the table, mm (0 = touching).
    pub lift_mm: f64,
    /// Linear reflectance of the skin on the Y plane.
    pub albedo: f64,
    /// Whether the hand and forearm are drawn behind the finger (false: a finger alone).
    pub hand: bool,
}

impl Finger {
    /// An adult index finger (17 mm wide, 75 mm long, 25 degrees up) pressing on `tip_mm`,
    /// pointing along `angle_deg`, with its hand and forearm.
    pub fn new(tip_mm: [f64; 2], angle_deg: f64) -> Finger {
        Finger {
            tip_mm,
            angle_deg,
            width_mm: 17.0,
            length_mm: 75.0,
            pitch_deg: 25.0,
            lift_mm: 0.0,
            albedo: SKIN_ALBEDO,
            hand: true,
        }
    }

    /// The solid parts: the finger first, then the hand (two capsules) and the forearm.
    pub fn capsules(&self) -> Vec<Capsule> {
        let (parts, n) = self.parts();
        parts[..n].to_vec()
    }

    /// The capsules of [`Finger::capsules`] without allocating: the array and how many of it
    /// are used.
    pub(crate) fn parts(&self) -> ([Capsule; 4], usize) {
        let r = 0.5 * self.width_mm;
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let back = [-c, -s];
        let side = [-s, c];
        let at = |p: [f64; 3], along: f64, rise_deg: f64| {
            let (sr, cr) = rise_deg.to_radians().sin_cos();
            [
                p[0] + back[0] * along * cr,
                p[1] + back[1] * along * cr,
                p[2] + along * sr,
            ]
        };
        let a = [self.tip_mm[0], self.tip_mm[1], self.lift_mm + r];
        let b = at(a, self.length_mm, self.pitch_deg);
        let finger = Capsule { a, b, r };
        let mut out = [finger; 4];
        if !self.hand {
            return (out, 1);
        }
        // The back of the hand: from just behind the knuckle, 60 mm toward the wrist.
        let rise = 0.5 * self.pitch_deg;
        let h0 = at([b[0], b[1], b[2] + 6.0], 12.0, rise);
        let h1 = at(h0, 60.0, rise);
        for (k, off) in [-17.0, 17.0].into_iter().enumerate() {
            let shift = |p: [f64; 3]| [p[0] + side[0] * off, p[1] + side[1] * off, p[2]];
            out[1 + k] = Capsule {
                a: shift(h0),
                b: shift(h1),
                r: 23.0,
            };
        }
        let w0 = at(h1, 20.0, rise);
        out[3] = Capsule {
            a: w0,
            b: at(w0, 260.0, rise),
            r: 32.0,
        };
        (out, 4)
    }

    /// Checks that the values are finite and plausible (width 5..=40 mm, length 10..=150 mm,
    /// pitch 10..=70 degrees, lift >= 0, albedo 0..=1).
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = [
            self.tip_mm[0],
            self.tip_mm[1],
            self.angle_deg,
            self.width_mm,
            self.length_mm,
            self.pitch_deg,
            self.lift_mm,
            self.albedo,
        ]
        .iter()
        .all(|v| v.is_finite())
            && (5.0..=40.0).contains(&self.width_mm)
            && (10.0..=150.0).contains(&self.length_mm)
            && (10.0..=70.0).contains(&self.pitch_deg)
            && self.lift_mm >= 0.0
            && (0.0..=1.0).contains(&self.albedo);
        if ok {
            Ok(())
        } else {
            Err(SimError::BadTag(format!(
                "finger at {:?} needs finite values, width 5..=40 mm, length 10..=150 mm, pitch 10..=70 degrees, lift >= 0, albedo 0..=1",
                self.tip_mm
            )))
        }
    }
}

/// A pen (or pencil) lying on the table: a long thin cylinder with rounded ends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pen {
    /// Centre of the pen on the table, mm.
    pub center_mm: [f64; 2],
    /// Direction of its axis, degrees from table +x.
    pub angle_deg: f64,
    /// End to end, mm.
    pub length_mm: f64,
    /// Radius of the barrel, mm.
    pub radius_mm: f64,
    /// Height of its underside above the table, mm (0 = lying on it).
    pub lift_mm: f64,
    /// Linear reflectance on the Y plane (0.05 black, 0.1-0.3 coloured).
    pub albedo: f64,
}

impl Pen {
    /// A dark 140 mm pen, 9 mm thick, lying at `center_mm` along `angle_deg`.
    pub fn new(center_mm: [f64; 2], angle_deg: f64) -> Pen {
        Pen {
            center_mm,
            angle_deg,
            length_mm: 140.0,
            radius_mm: 4.5,
            lift_mm: 0.0,
            albedo: 0.06,
        }
    }

    /// The barrel as one capsule.
    pub fn capsule(&self) -> Capsule {
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let h = (0.5 * self.length_mm - self.radius_mm).max(0.0);
        let z = self.lift_mm + self.radius_mm;
        Capsule {
            a: [self.center_mm[0] - c * h, self.center_mm[1] - s * h, z],
            b: [self.center_mm[0] + c * h, self.center_mm[1] + s * h, z],
            r: self.radius_mm,
        }
    }

    /// Checks that the values are finite and plausible (radius 1..=20 mm, length at least
    /// the diameter and at most 500 mm, lift >= 0, albedo 0..=1).
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = [
            self.center_mm[0],
            self.center_mm[1],
            self.angle_deg,
            self.length_mm,
            self.radius_mm,
            self.lift_mm,
            self.albedo,
        ]
        .iter()
        .all(|v| v.is_finite())
            && (1.0..=20.0).contains(&self.radius_mm)
            && (2.0 * self.radius_mm..=500.0).contains(&self.length_mm)
            && self.lift_mm >= 0.0
            && (0.0..=1.0).contains(&self.albedo);
        if ok {
            Ok(())
        } else {
            Err(SimError::BadTag(format!(
                "pen at {:?} needs finite values, radius 1..=20 mm, length 2 radii..=500 mm, lift >= 0, albedo 0..=1",
                self.center_mm
            )))
        }
    }
}

/// Another card (plain paper, sharp straight edges) lying flat over part of a tag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cover {
    /// Centre of the card on the table, mm.
    pub center_mm: [f64; 2],
    /// Angle from table +x to the card's first side (`size_mm[0]`), degrees, counter-clockwise.
    pub angle_deg: f64,
    /// Sides of the card, mm: along its x axis, along its y axis.
    pub size_mm: [f64; 2],
    /// Height of the card above the table, mm (a sheet lying on a tag: 0.2-1).
    pub height_mm: f64,
    /// Linear reflectance of its paper on the Y plane.
    pub albedo: f64,
}

impl Cover {
    /// A white card of `size_mm` lying 0.4 mm up at `center_mm`, turned `angle_deg`.
    pub fn new(center_mm: [f64; 2], angle_deg: f64, size_mm: [f64; 2]) -> Cover {
        Cover {
            center_mm,
            angle_deg,
            size_mm,
            height_mm: 0.4,
            albedo: 0.82,
        }
    }

    /// A white card of `size_mm` whose leading edge (a `size_mm[0]` side) runs through
    /// `edge_mm`, square to `advance_deg`, the card lying behind that edge (on the side
    /// opposite `advance_deg`) and centred on `edge_mm` along it.
    pub fn edge_at(edge_mm: [f64; 2], advance_deg: f64, size_mm: [f64; 2]) -> Cover {
        let (s, c) = advance_deg.to_radians().sin_cos();
        let h = 0.5 * size_mm[1];
        Cover::new(
            [edge_mm[0] - c * h, edge_mm[1] - s * h],
            advance_deg - 90.0,
            size_mm,
        )
    }

    /// Signed distance (mm, negative inside) from table point `(x, y)` to the card's outline
    /// as seen from straight above.
    pub fn sdf(&self, x: f64, y: f64) -> f64 {
        let (s, c) = self.angle_deg.to_radians().sin_cos();
        let (dx, dy) = (x - self.center_mm[0], y - self.center_mm[1]);
        let lx = (c * dx + s * dy).abs() - 0.5 * self.size_mm[0];
        let ly = (-s * dx + c * dy).abs() - 0.5 * self.size_mm[1];
        (lx.max(0.0).powi(2) + ly.max(0.0).powi(2)).sqrt() + lx.max(ly).min(0.0)
    }

    /// Checks that the values are finite and plausible (sides 1..=1000 mm, height 0..=50 mm,
    /// albedo 0..=1).
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = [
            self.center_mm[0],
            self.center_mm[1],
            self.angle_deg,
            self.size_mm[0],
            self.size_mm[1],
            self.height_mm,
            self.albedo,
        ]
        .iter()
        .all(|v| v.is_finite())
            && self.size_mm.iter().all(|s| (1.0..=1000.0).contains(s))
            && (0.0..=50.0).contains(&self.height_mm)
            && (0.0..=1.0).contains(&self.albedo);
        if ok {
            Ok(())
        } else {
            Err(SimError::BadTag(format!(
                "card at {:?} needs finite values, sides 1..=1000 mm, height 0..=50 mm, albedo 0..=1",
                self.center_mm
            )))
        }
    }
}

/// A segment from `a` to `b` (table frame, mm) swept by a ball of radius `r`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capsule {
    /// One end of the axis.
    pub a: [f64; 3],
    /// The other end of the axis.
    pub b: [f64; 3],
    /// Radius, mm.
    pub r: f64,
}

impl Capsule {
    /// Whether the segment from `p` to `q` passes through the capsule.
    pub fn hit_by(&self, p: [f64; 3], q: [f64; 3]) -> bool {
        seg_seg(p, q, self.a, self.b).0 < self.r * self.r
    }
}

/// Something over the tags other than a flat [`crate::Hand`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Occluder {
    /// A fingertip with its hand and forearm.
    Finger(Finger),
    /// A pen lying on the table.
    Pen(Pen),
    /// Another card's edge lying over a tag.
    Cover(Cover),
}

impl Occluder {
    /// Checks the shape's values.
    pub fn validate(&self) -> Result<(), SimError> {
        match self {
            Occluder::Finger(f) => f.validate(),
            Occluder::Pen(p) => p.validate(),
            Occluder::Cover(c) => c.validate(),
        }
    }

    /// Height of its lowest part above the table, mm: the renderer draws occluders and hands
    /// from the lowest up.
    pub fn base_height_mm(&self) -> f64 {
        match self {
            Occluder::Finger(f) => f.lift_mm,
            Occluder::Pen(p) => p.lift_mm,
            Occluder::Cover(c) => c.height_mm,
        }
    }

    /// Linear reflectance on the Y plane.
    pub fn albedo(&self) -> f64 {
        match self {
            Occluder::Finger(f) => f.albedo,
            Occluder::Pen(p) => p.albedo,
            Occluder::Cover(c) => c.albedo,
        }
    }

    /// The capsules it is made of (none for a card).
    pub fn capsules(&self) -> Vec<Capsule> {
        match self {
            Occluder::Finger(f) => f.capsules(),
            Occluder::Pen(p) => vec![p.capsule()],
            Occluder::Cover(_) => Vec::new(),
        }
    }

    /// Whether it lies between the camera's optical centre `camera` and table-frame point
    /// `p` (mm), so that the camera sees it there and not `p`.
    pub fn hides(&self, camera: [f64; 3], p: [f64; 3]) -> bool {
        match self {
            Occluder::Cover(c) => {
                let z = c.height_mm;
                if !(p[2] < z && z < camera[2]) {
                    return false;
                }
                let s = (z - p[2]) / (camera[2] - p[2]);
                c.sdf(p[0] + s * (camera[0] - p[0]), p[1] + s * (camera[1] - p[1])) < 0.0
            }
            Occluder::Finger(f) => {
                let (parts, n) = f.parts();
                parts[..n].iter().any(|k| k.hit_by(p, camera))
            }
            Occluder::Pen(pen) => pen.capsule().hit_by(p, camera),
        }
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Closest points of segments `p1 q1` and `p2 q2`: (squared distance, parameter on the first,
/// parameter on the second), after Ericson, Real-Time Collision Detection 5.1.9.
pub(crate) fn seg_seg(p1: [f64; 3], q1: [f64; 3], p2: [f64; 3], q2: [f64; 3]) -> (f64, f64, f64) {
    const EPS: f64 = 1e-12;
    let d1 = sub(q1, p1);
    let d2 = sub(q2, p2);
    let r = sub(p1, p2);
    let a = dot(d1, d1);
    let e = dot(d2, d2);
    let f = dot(d2, r);
    let (s, t);
    if a <= EPS && e <= EPS {
        s = 0.0;
        t = 0.0;
    } else if a <= EPS {
        s = 0.0;
        t = (f / e).clamp(0.0, 1.0);
    } else {
        let c = dot(d1, r);
        if e <= EPS {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else {
            let b = dot(d1, d2);
            let denom = a * e - b * b;
            let s0 = if denom > EPS * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let t0 = (b * s0 + f) / e;
            if t0 < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t0 > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            } else {
                t = t0;
                s = s0;
            }
        }
    }
    let c1 = [p1[0] + d1[0] * s, p1[1] + d1[1] * s, p1[2] + d1[2] * s];
    let c2 = [p2[0] + d2[0] * t, p2[1] + d2[1] * t, p2[2] + d2[2] * t];
    let d = sub(c1, c2);
    (dot(d, d), s, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_is_right_for_crossing_and_parallel_segments() {
        let (d2, s, t) = seg_seg(
            [-1.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, -1.0, 2.0],
            [0.0, 1.0, 2.0],
        );
        assert!((d2 - 4.0).abs() < 1e-12 && (s - 0.5).abs() < 1e-12 && (t - 0.5).abs() < 1e-12);
        let (d2, _, _) = seg_seg(
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [3.0, 1.0, 0.0],
            [5.0, 1.0, 0.0],
        );
        assert!((d2 - 5.0).abs() < 1e-12, "{d2}");
    }

    #[test]
    fn a_finger_hides_the_point_it_presses_and_not_one_beside_it() {
        let f = Occluder::Finger(Finger::new([0.0, 0.0], 0.0));
        let cam = [0.0, -300.0, 600.0];
        assert!(f.hides(cam, [0.0, 0.0, 0.0]));
        assert!(!f.hides(cam, [30.0, 0.0, 0.0]));
        let c = Occluder::Cover(Cover::edge_at([0.0, 0.0], 0.0, [60.0, 40.0]));
        assert!(c.hides(cam, [-1.0, 0.0, 0.0]));
        assert!(!c.hides(cam, [1.0, 0.0, 0.0]));
    }
}
