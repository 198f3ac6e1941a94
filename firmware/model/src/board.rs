//! The board frame: which tags mark it, and conversions into and out of it.
//!
//! Board frame (docs/tag-spec.md, "Roles on the table"): origin at the centre of the
//! upper-left board tag, x toward the upper-right tag, y in the table plane toward the
//! lower side (the lower-right tag), z into the table, millimetres. Planar angles are
//! measured from board +x toward board +y. The box finds the frame in its camera frame and
//! sends it as the camera-from-board transform; the host maps tags through it; the
//! simulator and the tests lay it on their own table frame (x right, y away from the
//! viewer, z up) with [`BoardOnTable`].

use crate::linalg::{add, column, mat_t_vec, mat_vec, sub, Mat3, Vec3};
use crate::real::Real;
use crate::rotation::{planar_angle_deg, wrap_deg};

/// Which tag IDs mark the board's corners (configuration, from the tag-roles profile).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BoardIds {
    /// ID of the upper-left board tag (the origin).
    pub board_ul: u16,
    /// ID of the upper-right board tag (on the +x axis).
    pub board_ur: u16,
    /// ID of the lower-right board tag (on the +y side).
    pub board_lr: u16,
}

impl Default for BoardIds {
    /// The printed game set: tags 0, 1 and 2.
    fn default() -> Self {
        BoardIds {
            board_ul: 0,
            board_ur: 1,
            board_lr: 2,
        }
    }
}

impl BoardIds {
    /// True when `id` plays one of the board roles.
    pub fn is_board(&self, id: u16) -> bool {
        id == self.board_ul || id == self.board_ur || id == self.board_lr
    }

    /// The three IDs in the order upper-left, upper-right, lower-right.
    pub fn ids(&self) -> [u16; 3] {
        [self.board_ul, self.board_ur, self.board_lr]
    }
}

/// Board point `p` (mm, z into the table) in the camera frame, for the board-to-camera
/// rotation `r` and translation `t` (the board origin in the camera frame).
#[inline]
pub fn board_to_camera<T: Real>(r: &Mat3<T>, t: Vec3<T>, p: Vec3<T>) -> Vec3<T> {
    add(mat_vec(r, p), t)
}

/// Camera-frame point `p` in board coordinates (mm, z into the table): `R^T (p - t)`.
#[inline]
pub fn camera_to_board<T: Real>(r: &Mat3<T>, t: Vec3<T>, p: Vec3<T>) -> Vec3<T> {
    mat_t_vec(r, sub(p, t))
}

/// Planar pose `[x_mm, y_mm, theta_deg]` on the board of a tag whose camera-frame pose is
/// `(tag_r, tag_t)` (tag -> camera): its centre dropped onto the board plane and the angle
/// of its x axis from board +x toward +y. `None` when the result is not finite or the tag's
/// x axis is perpendicular to the board.
pub fn planar_from_camera<T: Real>(
    r: &Mat3<T>,
    t: Vec3<T>,
    tag_r: &Mat3<T>,
    tag_t: Vec3<T>,
) -> Option<[T; 3]> {
    let b = camera_to_board(r, t, tag_t);
    let u = mat_t_vec(r, column(tag_r, 0));
    let theta = planar_angle_deg(u[0], u[1])?;
    (b[0].is_finite() && b[1].is_finite()).then_some([b[0], b[1], theta])
}

/// A board point (mm) in whole tenths of a millimetre, as the wire's Board message carries
/// the board corners: rounded half away from zero (saturating at the `i32` range; NaN gives 0).
pub fn to_tenth_mm(mm: [f32; 2]) -> [i32; 2] {
    mm.map(|v| libm::roundf(v * 10.0) as i32)
}

/// The board point (mm) of one in whole tenths of a millimetre: the inverse of
/// [`to_tenth_mm`] to within 0.05 mm.
pub fn from_tenth_mm(tenths: [i32; 2]) -> [f32; 2] {
    tenths.map(|t| t as f32 * 0.1)
}

/// The board frame laid on a table frame whose z axis points up (toward the camera), as
/// the simulator's table: the board's z points down into the table, so its y axis is the
/// table's direction 90 degrees clockwise from its x axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardOnTable<T> {
    /// The board origin (upper-left tag centre) in table coordinates, mm.
    origin: [T; 2],
    /// Board +x as a unit vector in table coordinates.
    x_axis: [T; 2],
}

impl<T: Real> BoardOnTable<T> {
    /// The board whose upper-left tag is at `ul` and upper-right tag at `ur` (table mm);
    /// `None` when the two coincide or are not finite.
    pub fn from_tags(ul: [T; 2], ur: [T; 2]) -> Option<Self> {
        let d = [ur[0] - ul[0], ur[1] - ul[1]];
        let len = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if !(len.is_finite() && len > T::ZERO && ul[0].is_finite() && ul[1].is_finite()) {
            return None;
        }
        Some(BoardOnTable {
            origin: ul,
            x_axis: [d[0] / len, d[1] / len],
        })
    }

    /// A board of `area_mm` = (width, height) between its tag centres, centred on the table
    /// origin and aligned with the table's x axis (upper-left tag at (-w/2, h/2)).
    pub fn centred(area_mm: [T; 2]) -> Self {
        let half = T::lit(0.5);
        BoardOnTable {
            origin: [-(area_mm[0] * half), area_mm[1] * half],
            x_axis: [T::ONE, T::ZERO],
        }
    }

    /// Board point (mm) of the table point `p` (mm).
    pub fn to_board(&self, p: [T; 2]) -> [T; 2] {
        let d = [p[0] - self.origin[0], p[1] - self.origin[1]];
        let [a, b] = self.x_axis;
        [d[0] * a + d[1] * b, d[0] * b - d[1] * a]
    }

    /// Table point (mm) of the board point `q` (mm).
    pub fn to_table(&self, q: [T; 2]) -> [T; 2] {
        let [a, b] = self.x_axis;
        [
            self.origin[0] + q[0] * a + q[1] * b,
            self.origin[1] + q[0] * b - q[1] * a,
        ]
    }

    /// Board angle (degrees from board +x toward +y) of a table angle (counter-clockwise
    /// from table +x, seen from above); in (-180, 180] unless already just outside it.
    pub fn to_board_deg(&self, table_deg: T) -> T {
        let yaw = self.yaw_deg();
        let d = yaw - table_deg;
        if d > T::lit(180.0) || d <= T::lit(-180.0) {
            wrap_deg(d)
        } else {
            d
        }
    }

    /// Board planar pose `[x_mm, y_mm, theta_deg]` of the table planar pose `p` (the same
    /// three numbers in table mm and degrees): [`BoardOnTable::to_board`] and
    /// [`BoardOnTable::to_board_deg`] at once.
    pub fn to_board_pose(&self, p: [T; 3]) -> [T; 3] {
        let [x, y] = self.to_board([p[0], p[1]]);
        [x, y, self.to_board_deg(p[2])]
    }

    /// Table angle of a board angle (the inverse of [`BoardOnTable::to_board_deg`]).
    pub fn to_table_deg(&self, board_deg: T) -> T {
        wrap_deg(self.yaw_deg() - board_deg)
    }

    /// Table angle of board +x, degrees.
    fn yaw_deg(&self) -> T {
        self.x_axis[1].atan2(self.x_axis[0]).to_degrees()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::matrix_from_rotvec;

    #[test]
    fn default_ids_are_the_printed_set() {
        let ids = BoardIds::default();
        assert_eq!(ids.ids(), [0, 1, 2]);
        assert!(ids.is_board(2) && !ids.is_board(3));
    }

    #[test]
    fn tenths_of_a_millimetre_round_half_away_from_zero() {
        assert_eq!(to_tenth_mm([420.04, -0.05]), [4200, -1]);
        assert_eq!(to_tenth_mm([12.25, f32::NAN]), [123, 0]);
        assert_eq!(from_tenth_mm([4200, -15]), [420.0, -1.5]);
        for v in [-3276.7f32, -0.3, 0.0, 0.1, 299.9, 419.95] {
            let [t, _] = to_tenth_mm([v, 0.0]);
            assert_eq!(t, (v * 10.0).round() as i32);
            assert!((from_tenth_mm([t, 0])[0] - v).abs() <= 0.05 + 1e-4);
        }
    }

    #[test]
    fn centred_board_maps_its_corners_and_flips_angles() {
        // The simulator's default board: 420 x 300 mm between tag centres.
        let b = BoardOnTable::centred([420.0, 300.0]);
        assert_eq!(b.to_board([-210.0, 150.0]), [0.0, 0.0]);
        assert_eq!(b.to_board([210.0, 150.0]), [420.0, 0.0]);
        assert_eq!(b.to_board([210.0, -150.0]), [420.0, 300.0]);
        assert_eq!(b.to_board([12.5, -40.0]), [222.5, 190.0]);
        assert_eq!(b.to_table([222.5, 190.0]), [12.5, -40.0]);
        assert_eq!(b.to_board_deg(30.0), -30.0);
        assert_eq!(b.to_board_deg(-180.0), 180.0);
        assert_eq!(b.to_table_deg(-30.0), 30.0);
        assert_eq!(b.to_board_pose([12.5, -40.0, 30.0]), [222.5, 190.0, -30.0]);
    }

    #[test]
    fn turned_board_round_trips() {
        let b = BoardOnTable::from_tags([100.0, 50.0], [100.0, 350.0]).unwrap();
        // Board +x is table +y; board +y is table +x (clockwise from +y).
        let q = b.to_board([130.0, 90.0]);
        assert!(
            (q[0] - 40.0).abs() < 1e-12 && (q[1] - 30.0).abs() < 1e-12,
            "{q:?}"
        );
        let p = b.to_table(q);
        assert!((p[0] - 130.0).abs() < 1e-12 && (p[1] - 90.0).abs() < 1e-12);
        assert!((b.to_board_deg(0.0) - 90.0).abs() < 1e-12);
        assert!((b.to_table_deg(b.to_board_deg(-20.0)) + 20.0).abs() < 1e-12);
        assert!(BoardOnTable::from_tags([1.0, 1.0], [1.0, 1.0]).is_none());
    }

    #[test]
    fn camera_pose_of_a_tag_lands_on_the_board() {
        // Camera 500 mm above the board origin looking straight down (board = camera axes),
        // offset by (-100, -50): a tag 40 mm above board (200, 100), turned 30 degrees.
        let r = matrix_from_rotvec([0.0f64; 3]);
        let t = [-100.0, -50.0, 500.0];
        let tag_r = matrix_from_rotvec([0.0, 0.0, 30f64.to_radians()]);
        let p = planar_from_camera(&r, t, &tag_r, [100.0, 50.0, 460.0]).unwrap();
        assert!((p[0] - 200.0).abs() < 1e-12 && (p[1] - 100.0).abs() < 1e-12);
        assert!((p[2] - 30.0).abs() < 1e-9, "{p:?}");
        let c = board_to_camera(&r, t, [200.0, 100.0, -40.0]);
        assert_eq!(c, [100.0, 50.0, 460.0]);
        assert_eq!(camera_to_board(&r, t, c), [200.0, 100.0, -40.0]);
    }
}
