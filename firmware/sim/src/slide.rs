//! Cards pushed across the table by a fingertip, and random sequences of such pushes.
//!
//! A [`Slide`] moves one tag from a start pose to an end pose along a straight line, turning
//! on the way, with a minimum-jerk profile (zero speed and acceleration at both ends, peak
//! speed 1.875 times the mean). The fingertip comes down on a corner or an edge of the card
//! before the push, rides on that point of the card during it, rests there a while after the
//! stop, then lifts away. [`SlideSequence::random`] lays a few cards on a board and pushes
//! one or two at a time; [`SlideSequence::scene_at`] gives the scene at any time.
//!
//! The renderer smears a moving tag along its velocity (motion blur) but not along its turn;
//! fingers are drawn sharp.

use crate::domain::Domain;
use crate::occluder::{skin_albedo, Finger, Occluder};
use crate::render::Planar;
use crate::rng::{mix, Rng};
use crate::scene::{paper_in_view, squares_overlap, Scenario, Scene, TagPlacement};
use crate::tag::SPEC_SIZE_MM;
use crate::SimError;
use trax_model::tag::OUTER_HALF_MM;

/// The fastest push [`SlideSequence::random`] draws, mm/s (peak speed).
pub const MAX_PEAK_SPEED_MM_S: f64 = 300.0;
/// The shortest and longest push [`SlideSequence::random`] draws, mm.
pub const SLIDE_DISTANCE_MM: [f64; 2] = [100.0, 300.0];
/// The largest turn during one push [`SlideSequence::random`] draws, degrees.
pub const MAX_TURN_DEG: f64 = 30.0;
/// Peak of [`min_jerk_rate`]: a minimum-jerk move's peak speed over its mean speed.
pub const MIN_JERK_PEAK: f64 = 1.875;
/// How high the finger is when it starts to come down or has lifted away, mm.
pub const FINGER_HOVER_MM: f64 = 50.0;
/// How far back (against its pointing direction) the finger comes from and goes to, mm.
pub const FINGER_RETREAT_MM: f64 = 60.0;

/// The minimum-jerk profile: the share of the way done at time share `tau` (clamped to
/// 0..=1): `10 tau^3 - 15 tau^4 + 6 tau^5`.
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The derivative of [`min_jerk`] by `tau`: `30 tau^2 (1 - tau)^2`, 0 outside 0..1 and at
/// both ends, [`MIN_JERK_PEAK`] at the middle.
pub fn min_jerk_rate(tau: f64) -> f64 {
    if !(0.0..=1.0).contains(&tau) {
        return 0.0;
    }
    30.0 * tau * tau * (1.0 - tau) * (1.0 - tau)
}

/// Where on the card the fingertip rests while it pushes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Contact {
    /// Over outer-square corner `k` (docs/tag-spec.md order: 0 top-left, 1 top-right,
    /// 2 bottom-right, 3 bottom-left).
    Corner(u8),
    /// On outer side `side` (0 top, 1 right, 2 bottom, 3 left: from corner `side` to corner
    /// `side + 1`), `along` of the way (0..=1) from its first corner.
    Edge {
        /// The side, 0..=3.
        side: u8,
        /// Share of the way along it, 0..=1.
        along: f64,
    },
}

impl Contact {
    /// The contact point in the tag frame (mm) of a tag of side `size_mm`, `inset_mm` inside
    /// the outer outline (toward the centre; a corner moves that much along both axes;
    /// negative is outside, on the quiet zone).
    pub fn point(&self, size_mm: f64, inset_mm: f64) -> [f64; 2] {
        let h = OUTER_HALF_MM as f64 * size_mm / SPEC_SIZE_MM;
        let c = [[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]];
        match *self {
            Contact::Corner(k) => {
                let d = c[k as usize % 4];
                [d[0] * (h - inset_mm), d[1] * (h - inset_mm)]
            }
            Contact::Edge { side, along } => {
                let a = c[side as usize % 4];
                let b = c[(side as usize + 1) % 4];
                let f = along.clamp(0.0, 1.0);
                let p = [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
                // The inward normal of the side.
                let n = [-(a[0] + b[0]) / 2.0, -(a[1] + b[1]) / 2.0];
                [p[0] * h + n[0] * inset_mm, p[1] * h + n[1] * inset_mm]
            }
        }
    }
}

/// A tag pushed by a fingertip from `start` to `end`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Slide {
    /// The tag's pose before the push.
    pub start: Planar,
    /// The tag's pose after it (the turn is `end.theta - start.theta` wrapped to +-180).
    pub end: Planar,
    /// When the push starts, s.
    pub start_s: f64,
    /// How long it takes, s.
    pub duration_s: f64,
    /// Where the fingertip rests on the card.
    pub contact: Contact,
    /// How far inside the outer outline the fingertip's pad sits, mm.
    pub inset_mm: f64,
    /// Side of the tag's outer square, mm.
    pub size_mm: f64,
    /// The finger's shape; its `tip_mm` and `lift_mm` are set per time, and its `angle_deg`
    /// is its direction at the start (it turns with the card).
    pub finger: Finger,
    /// How long the finger takes to come down before the push, s.
    pub arrive_s: f64,
    /// How long it rests on the card after the stop, s.
    pub hold_s: f64,
    /// How long it takes to lift away, s.
    pub lift_s: f64,
}

/// A pushed tag and its finger at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlideState {
    /// The tag's pose.
    pub tag: Planar,
    /// Its velocity, mm/s.
    pub velocity_mm_s: [f64; 2],
    /// Its rate of turn, degrees/s, counter-clockwise.
    pub turn_deg_s: f64,
    /// The finger, while it is near the card.
    pub finger: Option<Finger>,
}

fn wrap_deg(a: f64) -> f64 {
    (a + 180.0).rem_euclid(360.0) - 180.0
}

impl Slide {
    /// A push of a 50 mm tag from `start` to `end` beginning at `start_s`, timed so that its
    /// peak speed is `peak_speed_mm_s`, the fingertip (an adult finger pointing along the
    /// push) on `contact` 3 mm inside the outline, coming down 0.4 s before, resting 0.8 s
    /// after the stop and lifting away in 0.4 s.
    pub fn new(
        start: Planar,
        end: Planar,
        contact: Contact,
        start_s: f64,
        peak_speed_mm_s: f64,
    ) -> Slide {
        let d = (end.x_mm - start.x_mm).hypot(end.y_mm - start.y_mm);
        let heading = (end.y_mm - start.y_mm)
            .atan2(end.x_mm - start.x_mm)
            .to_degrees();
        Slide {
            start,
            end,
            start_s,
            duration_s: (MIN_JERK_PEAK * d / peak_speed_mm_s.max(1e-6)).max(0.05),
            contact,
            inset_mm: 3.0,
            size_mm: SPEC_SIZE_MM,
            finger: Finger::new([0.0, 0.0], heading),
            arrive_s: 0.4,
            hold_s: 0.8,
            lift_s: 0.4,
        }
    }

    /// Straight-line length of the push, mm.
    pub fn distance_mm(&self) -> f64 {
        (self.end.x_mm - self.start.x_mm).hypot(self.end.y_mm - self.start.y_mm)
    }

    /// The turn during the push, degrees (counter-clockwise, within +-180).
    pub fn turn_deg(&self) -> f64 {
        wrap_deg(self.end.theta_deg - self.start.theta_deg)
    }

    /// The tag's peak speed, mm/s (at the middle of the push).
    pub fn peak_speed_mm_s(&self) -> f64 {
        MIN_JERK_PEAK * self.distance_mm() / self.duration_s
    }

    /// When the tag stops, s.
    pub fn stop_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// When the finger starts to come down, s.
    pub fn finger_from_s(&self) -> f64 {
        self.start_s - self.arrive_s
    }

    /// When the finger has lifted away, s.
    pub fn finger_until_s(&self) -> f64 {
        self.stop_s() + self.hold_s + self.lift_s
    }

    fn tau(&self, t: f64) -> f64 {
        (t - self.start_s) / self.duration_s
    }

    /// The tag's pose at `t` (the start pose before the push, the end pose after it).
    pub fn pose_at(&self, t: f64) -> Planar {
        let s = min_jerk(self.tau(t));
        Planar {
            x_mm: self.start.x_mm + s * (self.end.x_mm - self.start.x_mm),
            y_mm: self.start.y_mm + s * (self.end.y_mm - self.start.y_mm),
            theta_deg: self.start.theta_deg + s * self.turn_deg(),
        }
    }

    /// The tag's velocity at `t`, mm/s (zero outside the push).
    pub fn velocity_at(&self, t: f64) -> [f64; 2] {
        let k = min_jerk_rate(self.tau(t)) / self.duration_s;
        [
            k * (self.end.x_mm - self.start.x_mm),
            k * (self.end.y_mm - self.start.y_mm),
        ]
    }

    /// The tag's rate of turn at `t`, degrees/s.
    pub fn turn_rate_at(&self, t: f64) -> f64 {
        min_jerk_rate(self.tau(t)) / self.duration_s * self.turn_deg()
    }

    /// The finger at `t`: coming down onto the contact point, riding on it, resting, lifting
    /// away; `None` before it comes and after it has gone.
    pub fn finger_at(&self, t: f64) -> Option<Finger> {
        if !(t >= self.finger_from_s() && t < self.finger_until_s()) {
            return None;
        }
        let pose = self.pose_at(t);
        let tag = TagPlacement::new(0, pose.x_mm, pose.y_mm, pose.theta_deg);
        let p = self.contact.point(self.size_mm, self.inset_mm);
        let w = tag.to_world([p[0], p[1], 0.0]);
        let mut f = self.finger;
        f.angle_deg = self.finger.angle_deg + (pose.theta_deg - self.start.theta_deg);
        // 0 while touching, 1 hovering away.
        let away = if t < self.start_s {
            1.0 - min_jerk((t - self.finger_from_s()) / self.arrive_s.max(1e-6))
        } else if t < self.stop_s() + self.hold_s {
            0.0
        } else {
            min_jerk((t - self.stop_s() - self.hold_s) / self.lift_s.max(1e-6))
        };
        let (s, c) = f.angle_deg.to_radians().sin_cos();
        let back = away * FINGER_RETREAT_MM;
        f.tip_mm = [w[0] - c * back, w[1] - s * back];
        f.lift_mm = away * FINGER_HOVER_MM;
        Some(f)
    }

    /// The tag and its finger at `t`.
    pub fn at(&self, t: f64) -> SlideState {
        SlideState {
            tag: self.pose_at(t),
            velocity_mm_s: self.velocity_at(t),
            turn_deg_s: self.turn_rate_at(t),
            finger: self.finger_at(t),
        }
    }

    /// Moves `tag` to its pose at `t` and gives it its velocity (for motion blur).
    pub fn place(&self, t: f64, tag: &mut TagPlacement) {
        let p = self.pose_at(t);
        tag.x_mm = p.x_mm;
        tag.y_mm = p.y_mm;
        tag.theta_deg = p.theta_deg;
        tag.velocity_mm_s = self.velocity_at(t);
    }

    /// Checks that the values are finite, the durations positive (arrival, hold and lift may
    /// be 0), the finger valid and the tag side 5..=500 mm.
    pub fn validate(&self) -> Result<(), SimError> {
        let vals = [
            self.start.x_mm,
            self.start.y_mm,
            self.start.theta_deg,
            self.end.x_mm,
            self.end.y_mm,
            self.end.theta_deg,
            self.start_s,
            self.duration_s,
            self.inset_mm,
            self.arrive_s,
            self.hold_s,
            self.lift_s,
        ];
        let ok = vals.iter().all(|v| v.is_finite())
            && self.duration_s > 0.0
            && self.arrive_s >= 0.0
            && self.hold_s >= 0.0
            && self.lift_s >= 0.0
            && (5.0..=500.0).contains(&self.size_mm);
        if !ok {
            return Err(SimError::BadTag(format!(
                "slide from {:?} needs finite values, a positive duration, non-negative finger times and a side of 5..=500 mm",
                self.start
            )));
        }
        self.finger.validate()
    }
}

/// A few cards on a board and pushes of one or two of them at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct SlideSequence {
    /// The board at time 0: every tag at its first pose, no fingers.
    pub scene: Scene,
    /// The pushes: the index of the pushed tag in `scene.tags` and its slide, in order of
    /// start. One tag's slides never overlap in time and each starts where the last ended.
    pub slides: Vec<(usize, Slide)>,
    /// When the last finger has gone (plus a pause), s.
    pub duration_s: f64,
}

impl SlideSequence {
    /// A random sequence from `seed`: a [`Domain::scene`] of 3 to 6 tags under `scenario`,
    /// seen from 450-650 mm up, then 3 to 5 pushes one after another (a pause of 0.3-1 s
    /// between), each of one tag or (35 %) two at once: 100-300 mm, peak speed 120-300 mm/s,
    /// a turn of up to 30 degrees, the fingertip on the trailing corner or edge of the card,
    /// pointing along the push give or take 25 degrees, every card staying in view and clear
    /// of the others. The same arguments give the same sequence.
    pub fn random(
        seed: u64,
        scenario: Scenario,
        width: usize,
        height: usize,
    ) -> Result<SlideSequence, SimError> {
        let mut rng = Rng::new(mix(seed ^ 0x0051_1de5));
        let n_tags = 3 + (rng.next_u64() % 4) as usize;
        let domain = Domain::default();
        let mut scene = domain.scene(seed, scenario, n_tags, width, height)?;
        // Raise the camera so that 300 mm pushes fit in view; the tags stay in view.
        scene.placement.height_mm = rng.range(450.0, 650.0);
        let (camera, placement) = (scene.camera, scene.placement);
        scene
            .tags
            .retain(|t| paper_in_view(&camera, &placement, t, 3.0));
        domain.light_scene(seed, &mut scene);
        let mut poses: Vec<Planar> = scene
            .tags
            .iter()
            .map(|t| Planar {
                x_mm: t.x_mm,
                y_mm: t.y_mm,
                theta_deg: t.theta_deg,
            })
            .collect();
        let mut slides: Vec<(usize, Slide)> = Vec::new();
        let mut t = rng.range(0.3, 0.8);
        let pushes = 3 + rng.next_u64() % 3;
        for _ in 0..pushes {
            let n = scene.tags.len();
            if n == 0 {
                break;
            }
            let movers = if n >= 2 && rng.f64() < 0.35 { 2 } else { 1 };
            let first = (rng.next_u64() % n as u64) as usize;
            let second = (first + 1 + (rng.next_u64() % (n as u64 - 1).max(1)) as usize) % n;
            let mut planned: Vec<(usize, Slide)> = Vec::new();
            for (j, &i) in [first, second][..movers].iter().enumerate() {
                let start_s = t + rng.range(0.3, 0.6) + j as f64 * rng.range(0.0, 0.3);
                if let Some(s) = plan_slide(&mut rng, &scene, &poses, &planned, i, start_s) {
                    planned.push((i, s));
                }
            }
            let mut end = t + 0.5;
            for (i, s) in &planned {
                poses[*i] = s.end;
                end = end.max(s.finger_until_s());
            }
            slides.extend(planned);
            t = end + rng.range(0.3, 1.0);
        }
        slides.sort_by(|a, b| a.1.start_s.total_cmp(&b.1.start_s));
        Ok(SlideSequence {
            scene,
            slides,
            duration_s: t,
        })
    }

    /// Pose and velocity (mm/s) of tag `tag` at `t`; `None` if there is no such tag.
    pub fn tag_state_at(&self, tag: usize, t: f64) -> Option<(Planar, [f64; 2])> {
        let p = self.scene.tags.get(tag)?;
        let mut pose = Planar {
            x_mm: p.x_mm,
            y_mm: p.y_mm,
            theta_deg: p.theta_deg,
        };
        let mut v = [0.0, 0.0];
        for (_, s) in self
            .slides
            .iter()
            .filter(|(i, s)| *i == tag && t >= s.start_s)
        {
            pose = s.pose_at(t);
            v = s.velocity_at(t);
        }
        Some((pose, v))
    }

    /// The scene at `t`: every tag at its pose with its velocity, a finger for every push
    /// whose finger is near its card then.
    pub fn scene_at(&self, t: f64) -> Scene {
        let mut scene = self.scene.clone();
        for i in 0..scene.tags.len() {
            if let Some((p, v)) = self.tag_state_at(i, t) {
                let tag = &mut scene.tags[i];
                tag.x_mm = p.x_mm;
                tag.y_mm = p.y_mm;
                tag.theta_deg = p.theta_deg;
                tag.velocity_mm_s = v;
            }
        }
        for (_, s) in &self.slides {
            if let Some(f) = s.finger_at(t) {
                scene.occluders.push(Occluder::Finger(f));
            }
        }
        scene
    }
}

/// A push of tag `i` from its pose in `poses` starting at `start_s` that keeps it in view and
/// clear of the resting tags and of the pushes in `planned` (which run at the same time).
fn plan_slide(
    rng: &mut Rng,
    scene: &Scene,
    poses: &[Planar],
    planned: &[(usize, Slide)],
    i: usize,
    start_s: f64,
) -> Option<Slide> {
    let at_tag = |j: usize, p: Planar| {
        let mut t = scene.tags[j];
        t.x_mm = p.x_mm;
        t.y_mm = p.y_mm;
        t.theta_deg = p.theta_deg;
        t
    };
    let start = poses[i];
    for _ in 0..300 {
        let d = rng.range(SLIDE_DISTANCE_MM[0], SLIDE_DISTANCE_MM[1]);
        let heading = rng.range(-180.0, 180.0);
        let (sh, ch) = heading.to_radians().sin_cos();
        let end = Planar {
            x_mm: start.x_mm + d * ch,
            y_mm: start.y_mm + d * sh,
            theta_deg: start.theta_deg + rng.range(-MAX_TURN_DEG, MAX_TURN_DEG),
        };
        let peak = rng.range(120.0, MAX_PEAK_SPEED_MM_S);
        // The trailing corner or edge: the one facing most against the push.
        let m = heading - start.theta_deg;
        let facing = |dirs: [f64; 4]| {
            (0..4u8)
                .min_by(|&a, &b| {
                    let ca = (dirs[a as usize] - m).to_radians().cos();
                    let cb = (dirs[b as usize] - m).to_radians().cos();
                    ca.total_cmp(&cb)
                })
                .unwrap_or(0)
        };
        let contact = if rng.f64() < 0.5 {
            Contact::Corner(facing([135.0, 45.0, -45.0, -135.0]))
        } else {
            Contact::Edge {
                side: facing([90.0, 0.0, -90.0, 180.0]),
                along: rng.range(0.25, 0.75),
            }
        };
        let mut s = Slide::new(start, end, contact, start_s, peak);
        s.inset_mm = rng.range(1.0, 6.0);
        s.size_mm = scene.tags[i].size_mm;
        s.finger.angle_deg = heading + rng.range(-25.0, 25.0);
        s.finger.width_mm = rng.range(15.0, 20.0);
        s.finger.length_mm = rng.range(65.0, 85.0);
        s.finger.pitch_deg = rng.range(20.0, 40.0);
        s.finger.albedo = skin_albedo(rng.f64());
        s.arrive_s = rng.range(0.3, 0.6);
        s.hold_s = rng.range(0.4, 1.2);
        s.lift_s = rng.range(0.3, 0.6);
        let clear = (0..=10).all(|k| {
            let tt = s.start_s + s.duration_s * k as f64 / 10.0;
            let me = at_tag(i, s.pose_at(tt));
            paper_in_view(&scene.camera, &scene.placement, &me, 3.0)
                && poses.iter().enumerate().all(|(j, p)| {
                    j == i
                        || planned.iter().any(|(o, _)| *o == j)
                        || !squares_overlap(&me, &at_tag(j, *p), 3.0)
                })
                && planned.iter().all(|(o, os)| {
                    *o != i && !squares_overlap(&me, &at_tag(*o, os.pose_at(tt)), 3.0)
                })
        });
        if clear {
            return Some(s);
        }
    }
    None
}
