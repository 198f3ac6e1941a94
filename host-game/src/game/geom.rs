//! Plane geometry in board millimetres: points, directions and rigid poses.
//!
//! The board frame has y toward the lower side of the board, so a positive angle turns
//! from +x toward +y (clockwise when the board is drawn like a screen).

use core::ops::{Add, Mul, Neg, Sub};

/// A point or vector on the board, in millimetres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec2 {
    /// Toward the upper-right board tag.
    pub x: f32,
    /// Toward the lower side of the board.
    pub y: f32,
}

impl Vec2 {
    /// The vector (x, y).
    pub const fn new(x: f32, y: f32) -> Self {
        Self { x, y }
    }

    /// The unit vector at `deg` degrees from +x toward +y.
    pub fn from_angle_deg(deg: f32) -> Self {
        let r = deg.to_radians();
        Self::new(r.cos(), r.sin())
    }

    /// Euclidean length.
    pub fn length(self) -> f32 {
        self.x.hypot(self.y)
    }

    /// Distance to `other`.
    pub fn distance(self, other: Vec2) -> f32 {
        (self - other).length()
    }

    /// Dot product.
    pub fn dot(self, other: Vec2) -> f32 {
        self.x * other.x + self.y * other.y
    }

    /// The z component of the cross product (positive when `other` lies toward +y of `self`).
    pub fn cross(self, other: Vec2) -> f32 {
        self.x * other.y - self.y * other.x
    }

    /// Angle from +x toward +y in degrees, in (-180, 180].
    pub fn angle_deg(self) -> f32 {
        self.y.atan2(self.x).to_degrees()
    }

    /// This vector scaled to length 1, or `fallback` when it is (almost) zero.
    pub fn normalized_or(self, fallback: Vec2) -> Vec2 {
        let l = self.length();
        if l > 1e-6 {
            self * (1.0 / l)
        } else {
            fallback
        }
    }

    /// This vector turned by `deg` degrees (from +x toward +y).
    pub fn rotated_deg(self, deg: f32) -> Vec2 {
        let (s, c) = deg.to_radians().sin_cos();
        Vec2::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }

    /// True when both components are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f32> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f32) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

impl Neg for Vec2 {
    type Output = Vec2;
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}

/// A rigid pose on the board: where a tag's centre lies and where its +x axis points.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    /// Centre in board millimetres.
    pub pos: Vec2,
    /// Direction of the tag's +x axis, degrees from board +x toward +y.
    pub theta_deg: f32,
}

impl Pose {
    /// The pose at (x, y) mm turned by `theta_deg`.
    pub fn new(x: f32, y: f32, theta_deg: f32) -> Self {
        Self {
            pos: Vec2::new(x, y),
            theta_deg,
        }
    }

    /// A point given in the tag's local frame (u along +x, v toward +y at theta 0) on the board.
    pub fn apply(&self, local: Vec2) -> Vec2 {
        self.pos + local.rotated_deg(self.theta_deg)
    }

    /// A direction given in the local frame, on the board.
    pub fn apply_dir(&self, local: Vec2) -> Vec2 {
        local.rotated_deg(self.theta_deg)
    }

    /// The local point that [`Pose::apply`] takes to board point `p`.
    pub fn to_local(&self, p: Vec2) -> Vec2 {
        (p - self.pos).rotated_deg(-self.theta_deg)
    }

    /// The local direction that [`Pose::apply_dir`] takes to board direction `d`.
    pub fn to_local_dir(&self, d: Vec2) -> Vec2 {
        d.rotated_deg(-self.theta_deg)
    }
}

/// The smallest absolute difference between two angles, in degrees within [0, 180]:
/// `trax_model`'s, re-exported where the game's rules have always called it.
pub use trax_model::rotation::angle_diff_deg;
