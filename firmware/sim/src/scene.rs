//! Scene description: the table, the tags on it, hands over it, the light and the camera.
//!
//! A scene is plain data that a caller may change between frames (move a tag, add a hand);
//! [`Scene::random`] and [`Scene::board_default`] build the scenes the tests and demo use.

use crate::camera::{mat_vec, Camera, CameraPlacement, Mat3};
use crate::occluder::Occluder;
use crate::response::Response;
use crate::rng::Rng;
use crate::tag::{PAPER_HALF_FRACTION, SPEC_SIZE_MM};
use crate::SimError;
use trax_model::DICTIONARY_LEN;

/// Ink colour of a printed tag; all are dark on the Y plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Ink {
    /// Black laser or inkjet ink.
    Black,
    /// Dark blue (track pieces).
    DarkBlue,
    /// Dark green (track pieces).
    DarkGreen,
}

impl Ink {
    /// Linear reflectance on the Y plane.
    pub fn albedo(self) -> f32 {
        match self {
            Ink::Black => 0.04,
            Ink::DarkBlue => 0.065,
            Ink::DarkGreen => 0.08,
        }
    }

    /// The sRGB colour used on printed sheets.
    pub fn svg_color(self) -> &'static str {
        match self {
            Ink::Black => "#000000",
            Ink::DarkBlue => "#14287a",
            Ink::DarkGreen => "#145a28",
        }
    }
}

/// A glossy highlight: a lamp's mirror image on the tags' coated paper, added on top of the
/// diffuse light wherever a tag is (ink and paper alike, so it eats the tag's contrast).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gloss {
    /// Centre of the highlight on the table, mm.
    pub center_mm: [f64; 2],
    /// Gaussian radius, mm.
    pub sigma_mm: f64,
    /// Peak sensor value added (in units of the paper's diffuse level under ambient light).
    pub peak: f64,
}

impl Gloss {
    /// The highlight's contribution at table point `(x, y)` mm.
    #[inline]
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let dx = x - self.center_mm[0];
        let dy = y - self.center_mm[1];
        self.peak * (-(dx * dx + dy * dy) / (2.0 * self.sigma_mm * self.sigma_mm).max(1e-6)).exp()
    }
}

/// Linear reflectance of the tag paper.
pub const PAPER_ALBEDO: f32 = 0.85;

/// The table top.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Surface {
    /// Matte brown cardboard with fibres and mottling.
    Cardboard,
    /// Wooden planks with grain and dark joints.
    Wood,
    /// A nearly black table.
    Dark,
    /// Plain white paper (a calibration sheet larger than the view); not in [`Surface::ALL`].
    Paper,
    /// Strong wood: planks with sharp dark grain, dark knots, joints between and across
    /// planks (in [`Surface::TEXTURED`]).
    Oak,
    /// Walnut-dark wood with the grain, knots and joints of [`Surface::Oak`] (in
    /// [`Surface::TEXTURED_DARK`]).
    Walnut,
    /// Corrugated cardboard boxes: flutes, mottling, print, symbols, a barcode, packing tape
    /// and stains (in [`Surface::TEXTURED`]).
    Corrugated,
    /// A printed tablecloth, light ground: gingham, plaid, florals or polka dots (in
    /// [`Surface::TEXTURED`]).
    Tablecloth,
    /// A tablecloth as [`Surface::Tablecloth`] with a dark ground and mid-grey print (in
    /// [`Surface::TEXTURED_DARK`]).
    DarkTablecloth,
    /// Newspaper: columns of text, headlines, photographs, advertisements (in
    /// [`Surface::TEXTURED`]).
    Newspaper,
}

impl Surface {
    /// Every surface of the reference and randomised scenes.
    pub const ALL: [Surface; 3] = [Surface::Cardboard, Surface::Wood, Surface::Dark];

    /// The busy tables of the textured benchmark frames ([`crate::textured`]).
    pub const TEXTURED: [Surface; 4] = [
        Surface::Oak,
        Surface::Corrugated,
        Surface::Tablecloth,
        Surface::Newspaper,
    ];

    /// The busy dark tables of the textured frames' `dark_background` scenario.
    pub const TEXTURED_DARK: [Surface; 2] = [Surface::Walnut, Surface::DarkTablecloth];

    /// The stable name used on the command line and in truth files.
    pub fn name(self) -> &'static str {
        match self {
            Surface::Cardboard => "cardboard",
            Surface::Wood => "wood",
            Surface::Dark => "dark",
            Surface::Paper => "paper",
            Surface::Oak => "oak",
            Surface::Walnut => "walnut",
            Surface::Corrugated => "corrugated",
            Surface::Tablecloth => "tablecloth",
            Surface::DarkTablecloth => "dark_tablecloth",
            Surface::Newspaper => "newspaper",
        }
    }
}

/// The six lighting scenarios the tracker is measured on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scenario {
    /// Even indirect light, normal exposure.
    Indirect,
    /// Very low exposure with heavy sensor noise.
    Dim,
    /// A dark table: only the tags' paper is bright.
    DarkBackground,
    /// A lamp's direct hot spot that saturates around a few tags.
    DirectSpot,
    /// A hard shadow edge across half the table.
    HalfShadow,
    /// A strong smooth gradient across the table.
    Gradient,
}

/// A scenario name that is not one of [`Scenario::ALL`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UnknownScenario(pub String);

impl core::fmt::Display for UnknownScenario {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let names: Vec<&str> = Scenario::ALL.iter().map(|s| s.name()).collect();
        write!(
            f,
            "unknown scenario {:?}: valid names are {}",
            self.0,
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownScenario {}

impl Scenario {
    /// Every scenario, in the order the README lists their names.
    pub const ALL: [Scenario; 6] = [
        Scenario::Indirect,
        Scenario::Dim,
        Scenario::DarkBackground,
        Scenario::DirectSpot,
        Scenario::HalfShadow,
        Scenario::Gradient,
    ];

    /// The stable name used on the command line and in truth files.
    pub fn name(self) -> &'static str {
        match self {
            Scenario::Indirect => "indirect",
            Scenario::Dim => "dim",
            Scenario::DarkBackground => "dark_background",
            Scenario::DirectSpot => "direct_spot",
            Scenario::HalfShadow => "half_shadow",
            Scenario::Gradient => "gradient",
        }
    }

    /// Parses a name from [`Scenario::name`]; the error lists the valid names.
    pub fn from_name(name: &str) -> Result<Scenario, UnknownScenario> {
        Scenario::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| UnknownScenario(name.to_string()))
    }
}

impl core::str::FromStr for Scenario {
    type Err = UnknownScenario;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Scenario::from_name(s)
    }
}

/// A lamp's hot spot: Gaussian irradiance added on top of the ambient light.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spot {
    /// Centre on the table, mm.
    pub center_mm: [f64; 2],
    /// Gaussian radius (one sigma), mm.
    pub sigma_mm: f64,
    /// Added irradiance at the centre (ambient = 1).
    pub peak: f64,
}

/// A hard shadow edge: light is multiplied by `dark` on one side of a line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShadowEdge {
    /// A point on the edge, mm.
    pub point_mm: [f64; 2],
    /// Direction of the lit side's normal, degrees from table +x.
    pub normal_deg: f64,
    /// Light factor on the shadow side (0..1).
    pub dark: f64,
    /// Half width of the penumbra, mm (a hard edge is 1-3 mm).
    pub penumbra_mm: f64,
}

/// A smooth gradient: the light factor ramps from `from` to `to` over `length_mm`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GradientLight {
    /// Centre of the ramp, mm.
    pub center_mm: [f64; 2],
    /// Direction of increasing light, degrees from table +x.
    pub direction_deg: f64,
    /// Length of the ramp, mm.
    pub length_mm: f64,
    /// Factor at the dark end.
    pub from: f64,
    /// Factor at the bright end.
    pub to: f64,
}

/// The light on the table and the sensor's exposure and noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lighting {
    /// Ambient irradiance (1 = normal).
    pub ambient: f64,
    /// Optional lamp hot spot.
    pub spot: Option<Spot>,
    /// Optional hard shadow edge.
    pub shadow: Option<ShadowEdge>,
    /// Optional smooth gradient.
    pub gradient: Option<GradientLight>,
    /// Exposure: sensor value (1 = saturation) per unit of reflected light.
    pub gain: f64,
    /// Electrons at saturation; fewer means more shot noise.
    pub full_well_e: f64,
    /// Read noise, electrons (one sigma).
    pub read_noise_e: f64,
    /// Light fall-off toward the corners (0 none, 0.3 typical webcam).
    pub vignetting: f64,
}

impl Lighting {
    /// The lighting of `scenario` for a view centred at `center_mm` about `extent_mm` across,
    /// with a hot spot (for [`Scenario::DirectSpot`]) at `spot_mm`; `seed` varies angles.
    pub fn for_scenario(
        scenario: Scenario,
        center_mm: [f64; 2],
        extent_mm: f64,
        spot_mm: [f64; 2],
        seed: u64,
    ) -> Lighting {
        let mut rng = Rng::new(seed ^ 0x11a9);
        let angle = rng.range(0.0, 360.0);
        let mut l = Lighting {
            ambient: 1.0,
            spot: None,
            shadow: None,
            gradient: None,
            gain: 0.9,
            full_well_e: 8000.0,
            read_noise_e: 3.0,
            vignetting: 0.25,
        };
        match scenario {
            Scenario::Indirect => {}
            Scenario::Dim => {
                l.gain = 0.05;
                l.full_well_e = 1500.0;
                l.read_noise_e = 3.0;
            }
            Scenario::DarkBackground => {
                // Auto exposure on a mostly black view pushes the paper near saturation.
                l.gain = 1.12;
            }
            Scenario::DirectSpot => {
                l.ambient = 0.6;
                l.spot = Some(Spot {
                    center_mm: spot_mm,
                    sigma_mm: 0.12 * extent_mm.max(200.0),
                    peak: rng.range(4.0, 7.0),
                });
            }
            Scenario::HalfShadow => {
                l.ambient = 1.05;
                l.shadow = Some(ShadowEdge {
                    point_mm: [
                        center_mm[0] + rng.range(-0.1, 0.1) * extent_mm,
                        center_mm[1] + rng.range(-0.1, 0.1) * extent_mm,
                    ],
                    normal_deg: angle,
                    dark: 0.22,
                    penumbra_mm: 1.5,
                });
            }
            Scenario::Gradient => {
                l.ambient = 1.1;
                l.gradient = Some(GradientLight {
                    center_mm,
                    direction_deg: angle,
                    length_mm: extent_mm,
                    from: 0.12,
                    to: 1.0,
                });
            }
        }
        l
    }

    /// Irradiance at table point `(x, y)` (mm), before exposure.
    #[inline]
    pub fn irradiance(&self, x: f64, y: f64) -> f64 {
        let mut e = self.ambient;
        if let Some(s) = &self.shadow {
            let (sn, cs) = s.normal_deg.to_radians().sin_cos();
            let d = (x - s.point_mm[0]) * cs + (y - s.point_mm[1]) * sn;
            let w = s.penumbra_mm.max(1e-3);
            let k = smoothstep(-w, w, d);
            e *= s.dark + (1.0 - s.dark) * k;
        }
        if let Some(g) = &self.gradient {
            let (sn, cs) = g.direction_deg.to_radians().sin_cos();
            let d = (x - g.center_mm[0]) * cs + (y - g.center_mm[1]) * sn;
            let h = 0.5 * g.length_mm.max(1.0);
            e *= g.from + (g.to - g.from) * smoothstep(-h, h, d);
        }
        if let Some(s) = &self.spot {
            let dx = x - s.center_mm[0];
            let dy = y - s.center_mm[1];
            e += s.peak * (-(dx * dx + dy * dy) / (2.0 * s.sigma_mm * s.sigma_mm)).exp();
        }
        e
    }
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// One printed tag and where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TagPlacement {
    /// Dictionary ID (0..DICTIONARY_LEN).
    pub id: u16,
    /// Tag centre on the table, mm.
    pub x_mm: f64,
    /// Tag centre on the table, mm.
    pub y_mm: f64,
    /// Angle from table +x to tag +x, counter-clockwise from above, degrees.
    pub theta_deg: f64,
    /// Side of the outer square, mm (docs/tag-spec.md: 50).
    pub size_mm: f64,
    /// Height of the tag centre above the table, mm (0 = lying flat).
    pub lift_mm: f64,
    /// Rotation about the tag's own x axis, degrees: positive raises the slot side (a tag
    /// held tilted in a hand).
    pub tilt_deg: f64,
    /// Ink colour.
    pub ink: Ink,
    /// Velocity on the table, mm/s: the tag moves this much during the exposure (motion blur).
    pub velocity_mm_s: [f64; 2],
}

impl TagPlacement {
    /// A flat, still, black 50 mm tag.
    pub fn new(id: u16, x_mm: f64, y_mm: f64, theta_deg: f64) -> TagPlacement {
        TagPlacement {
            id,
            x_mm,
            y_mm,
            theta_deg,
            size_mm: SPEC_SIZE_MM,
            lift_mm: 0.0,
            tilt_deg: 0.0,
            ink: Ink::Black,
            velocity_mm_s: [0.0, 0.0],
        }
    }

    /// Rotation from the tag frame to the table frame: `Rz(theta) * Rx(tilt)`.
    pub fn world_from_tag(&self) -> Mat3 {
        let (st, ct) = self.theta_deg.to_radians().sin_cos();
        let (sa, ca) = self.tilt_deg.to_radians().sin_cos();
        [
            [ct, -st * ca, st * sa],
            [st, ct * ca, -ct * sa],
            [0.0, sa, ca],
        ]
    }

    /// The tag centre in the table frame, mm, shifted by `dt_s` seconds of motion.
    pub fn center_at(&self, dt_s: f64) -> [f64; 3] {
        [
            self.x_mm + self.velocity_mm_s[0] * dt_s,
            self.y_mm + self.velocity_mm_s[1] * dt_s,
            self.lift_mm,
        ]
    }

    /// A point of the tag frame (mm) in the table frame.
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        let r = mat_vec(&self.world_from_tag(), p);
        let c = self.center_at(0.0);
        [r[0] + c[0], r[1] + c[1], r[2] + c[2]]
    }

    /// Checks the ID, size (5..=500 mm), and that every value is finite.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.id as usize >= DICTIONARY_LEN {
            return Err(SimError::UnknownTagId(self.id));
        }
        let vals = [
            self.x_mm,
            self.y_mm,
            self.theta_deg,
            self.size_mm,
            self.lift_mm,
            self.tilt_deg,
            self.velocity_mm_s[0],
            self.velocity_mm_s[1],
        ];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(SimError::BadTag(format!(
                "tag {} has a non-finite value",
                self.id
            )));
        }
        if !(5.0..=500.0).contains(&self.size_mm) {
            return Err(SimError::BadTag(format!(
                "tag {} side {} mm must be 5..=500",
                self.id, self.size_mm
            )));
        }
        Ok(())
    }
}

/// A hand (with its forearm) held flat at some height over the table: a skin-toned palm with
/// four fingers and a thumb.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hand {
    /// Palm centre on the table, mm.
    pub x_mm: f64,
    /// Palm centre on the table, mm.
    pub y_mm: f64,
    /// Direction the fingers point, degrees from table +x (90 = reaching away from the viewer).
    pub angle_deg: f64,
    /// Size relative to an adult hand (palm about 85 mm wide).
    pub scale: f64,
    /// Height of the hand above the table, mm.
    pub height_mm: f64,
    /// Linear reflectance of the skin on the Y plane.
    pub albedo: f64,
}

impl Hand {
    /// An adult hand hovering 40 mm above `(x, y)`, fingers pointing along `angle_deg`.
    pub fn new(x_mm: f64, y_mm: f64, angle_deg: f64) -> Hand {
        Hand {
            x_mm,
            y_mm,
            angle_deg,
            scale: 1.0,
            height_mm: 40.0,
            albedo: 0.42,
        }
    }

    /// Signed distance (mm, negative inside) from table-frame point `(x, y)` at the hand's
    /// height to the hand's outline.
    pub fn sdf(&self, x: f64, y: f64) -> f64 {
        let (s, c) = (self.angle_deg - 90.0).to_radians().sin_cos();
        let dx = x - self.x_mm;
        let dy = y - self.y_mm;
        let k = 1.0 / self.scale.max(0.05);
        // Local frame: fingers toward +y.
        let lx = (c * dx + s * dy) * k;
        let ly = (-s * dx + c * dy) * k;
        hand_sdf(lx, ly) / k
    }

    /// Checks that the values are finite and plausible.
    pub fn validate(&self) -> Result<(), SimError> {
        let ok = [
            self.x_mm,
            self.y_mm,
            self.angle_deg,
            self.scale,
            self.height_mm,
            self.albedo,
        ]
        .iter()
        .all(|v| v.is_finite())
            && (0.05..=5.0).contains(&self.scale)
            && self.height_mm >= 0.0
            && (0.0..=1.0).contains(&self.albedo);
        if ok {
            Ok(())
        } else {
            Err(SimError::BadTag(format!(
                "hand at ({}, {}) needs finite values, scale 0.05..=5, height >= 0, albedo 0..=1",
                self.x_mm, self.y_mm
            )))
        }
    }
}

/// Local hand bounds (mm, scale 1): x from -85 to 85, y from -470 to 125.
pub(crate) const HAND_BOUNDS: [f64; 4] = [-85.0, -470.0, 85.0, 125.0];

fn capsule(px: f64, py: f64, a: [f64; 2], b: [f64; 2], r: f64) -> f64 {
    let (bx, by) = (b[0] - a[0], b[1] - a[1]);
    let (qx, qy) = (px - a[0], py - a[1]);
    let h = ((qx * bx + qy * by) / (bx * bx + by * by)).clamp(0.0, 1.0);
    let (ex, ey) = (qx - bx * h, qy - by * h);
    (ex * ex + ey * ey).sqrt() - r
}

pub(crate) fn hand_sdf(x: f64, y: f64) -> f64 {
    // Palm: a rounded box 84 x 90 mm.
    let qx = x.abs() - 27.0;
    let qy = y.abs() - 30.0;
    let outside = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt();
    let mut d = outside + qx.max(qy).min(0.0) - 15.0;
    const FINGERS: [([f64; 2], [f64; 2], f64); 6] = [
        ([-28.0, 35.0], [-33.0, 95.0], 8.5),
        ([-9.0, 40.0], [-10.0, 115.0], 9.0),
        ([10.0, 40.0], [12.0, 110.0], 9.0),
        ([28.0, 35.0], [34.0, 88.0], 8.0),
        ([-38.0, -15.0], [-72.0, 35.0], 10.5),
        ([0.0, -30.0], [0.0, -430.0], 36.0),
    ];
    for (a, b, r) in FINGERS {
        d = d.min(capsule(x, y, a, b, r));
    }
    d
}

/// Everything that determines a frame except the noise seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Intrinsics; its size must match the renderer's.
    pub camera: Camera,
    /// Extrinsics: where the camera is above the table.
    pub placement: CameraPlacement,
    /// The table top.
    pub surface: Surface,
    /// Seed of the table's texture.
    pub texture_seed: u64,
    /// The lighting scenario this scene was lit for (informational; `lighting` is what counts).
    pub scenario: Scenario,
    /// Light, exposure and sensor noise.
    pub lighting: Lighting,
    /// Tags in view (drawn far to near).
    pub tags: Vec<TagPlacement>,
    /// Hands (drawn over the tags).
    pub hands: Vec<Hand>,
    /// Fingertips, pens and cards' edges over the tags (drawn with the hands, lowest first).
    pub occluders: Vec<Occluder>,
    /// Defocus blur, Gaussian sigma in pixels (0 = sharp).
    pub defocus_px: f64,
    /// Shot and read noise on or off.
    pub noise: bool,
    /// Exposure time, ms (sets the length of motion blur).
    pub exposure_ms: f64,
    /// Tone curve, black level and compression of the delivered bytes.
    pub response: Response,
    /// A glossy highlight on the tags, if any.
    pub gloss: Option<Gloss>,
}

impl Scene {
    /// An empty cardboard table under `scenario` seen by `camera` from `placement`.
    pub fn new(camera: Camera, placement: CameraPlacement, scenario: Scenario) -> Scene {
        let extent = view_extent(&camera, &placement);
        Scene {
            camera,
            placement,
            surface: if scenario == Scenario::DarkBackground {
                Surface::Dark
            } else {
                Surface::Cardboard
            },
            texture_seed: 1,
            scenario,
            lighting: Lighting::for_scenario(
                scenario,
                placement.target_mm,
                extent,
                placement.target_mm,
                1,
            ),
            tags: Vec::new(),
            hands: Vec::new(),
            occluders: Vec::new(),
            defocus_px: 0.0,
            noise: true,
            exposure_ms: 16.0,
            response: Response::default(),
            gloss: None,
        }
    }

    /// A random scene: camera 350-700 mm up and tilted 0-40 degrees, `n_tags` flat
    /// non-overlapping tags fully in view with IDs cycling through the dictionary (repeats
    /// when `n_tags` > 13), random inks and surface (dark for `dark_background`), slight
    /// defocus, noise on. The same arguments give the same scene.
    pub fn random(
        seed: u64,
        scenario: Scenario,
        n_tags: usize,
        width: usize,
        height: usize,
    ) -> Result<Scene, SimError> {
        Scene::random_with_camera(seed, scenario, n_tags, Camera::with_size(width, height))
    }

    /// As [`Scene::random`], seen through `camera` (its size is the frame's).
    pub fn random_with_camera(
        seed: u64,
        scenario: Scenario,
        n_tags: usize,
        camera: Camera,
    ) -> Result<Scene, SimError> {
        camera.validate()?;
        let (width, height) = (camera.width, camera.height);
        let mut rng = Rng::new(seed);
        let paper = 2.0 * PAPER_HALF_FRACTION * SPEC_SIZE_MM;
        // Keep the tag density below what random placement can reach: raise the camera for
        // many tags.
        let fov = (width as f64 / camera.fx) * (height as f64 / camera.fy);
        let h_min = (n_tags as f64 * paper * paper / 0.3 / fov)
            .sqrt()
            .clamp(350.0, 700.0);
        let placement = CameraPlacement {
            height_mm: rng.range(h_min, 700.0),
            tilt_deg: rng.range(0.0, 40.0),
            target_mm: [rng.range(-100.0, 100.0), rng.range(-100.0, 100.0)],
            yaw_deg: rng.range(-10.0, 10.0),
        };
        let mut scene = Scene::new(camera, placement, scenario);
        scene.texture_seed = rng.next_u64();
        scene.surface = if scenario == Scenario::DarkBackground {
            Surface::Dark
        } else {
            Surface::ALL[(rng.next_u64() % 3) as usize]
        };
        scene.defocus_px = rng.range(0.2, 0.8);
        let first_id = (rng.next_u64() % DICTIONARY_LEN as u64) as usize;
        let inks = [Ink::Black, Ink::DarkBlue, Ink::DarkGreen];
        let margin = 3.0;
        let mut attempts = 0;
        while scene.tags.len() < n_tags && attempts < 4000 + 400 * n_tags {
            attempts += 1;
            let u = rng.range(margin, width as f64 - 1.0 - margin);
            let v = rng.range(margin, height as f64 - 1.0 - margin);
            let Some([x, y]) = pixel_on_table(&camera, &placement, u, v) else {
                continue;
            };
            let id = ((first_id + scene.tags.len()) % DICTIONARY_LEN) as u16;
            let mut t = TagPlacement::new(id, x, y, rng.range(-180.0, 180.0));
            t.ink = inks[(rng.next_u64() % 3) as usize];
            if !paper_in_view(&camera, &placement, &t, margin) {
                continue;
            }
            if scene.tags.iter().any(|o| squares_overlap(o, &t, 2.0)) {
                continue;
            }
            scene.tags.push(t);
        }
        if scene.tags.len() < n_tags {
            return Err(SimError::TooManyTags {
                asked: n_tags,
                placed: scene.tags.len(),
            });
        }
        let spot = scene
            .tags
            .get((rng.next_u64() % n_tags.max(1) as u64) as usize)
            .map_or(placement.target_mm, |t| [t.x_mm, t.y_mm]);
        let extent = view_extent(&camera, &placement);
        scene.lighting =
            Lighting::for_scenario(scenario, placement.target_mm, extent, spot, rng.next_u64());
        Ok(scene)
    }

    /// Whether a hand lies between the camera's optical centre and table-frame point `p`
    /// (mm), so that the camera sees the hand there and not `p`.
    pub fn hand_hides(&self, p: [f64; 3]) -> bool {
        let c = self.placement.center();
        self.hands.iter().any(|hand| {
            let z = hand.height_mm;
            if !(p[2] < z && z < c[2]) {
                return false;
            }
            let s = (z - c[2]) / (p[2] - c[2]);
            hand.sdf(c[0] + s * (p[0] - c[0]), c[1] + s * (p[1] - c[1])) < 0.0
        })
    }

    /// Whether an [`Occluder`] lies between the camera's optical centre and table-frame point
    /// `p` (mm).
    pub fn occluder_hides(&self, p: [f64; 3]) -> bool {
        let c = self.placement.center();
        self.occluders.iter().any(|o| o.hides(c, p))
    }

    /// The game set as the box sees it at 640x480: board tags 0, 1, 2 at the upper-left,
    /// upper-right and lower-right corners of a 420 x 300 mm play area centred on the table
    /// origin, the start tag 3 near the lower-left corner, and 12 track tags (IDs 4..=12,
    /// then 4, 5, 6 again) spread over the area; the camera 600 mm up, tilted 10 degrees.
    pub fn board_default(scenario: Scenario) -> Scene {
        let camera = Camera::default_640x480();
        let placement = CameraPlacement {
            height_mm: 600.0,
            tilt_deg: 10.0,
            target_mm: [0.0, 0.0],
            yaw_deg: 0.0,
        };
        let mut scene = Scene::new(camera, placement, scenario);
        scene.defocus_px = 0.4;
        let (hx, hy) = (BOARD_AREA_MM[0] / 2.0, BOARD_AREA_MM[1] / 2.0);
        scene.tags.push(TagPlacement::new(0, -hx, hy, 0.0));
        scene.tags.push(TagPlacement::new(1, hx, hy, 0.0));
        scene.tags.push(TagPlacement::new(2, hx, -hy, 0.0));
        scene
            .tags
            .push(TagPlacement::new(3, -hx + 10.0, -hy + 10.0, 15.0));
        let ids = [4u16, 5, 6, 7, 8, 9, 10, 11, 12, 4, 5, 6];
        for (k, id) in ids.iter().enumerate() {
            let col = k % 4;
            let row = k / 4;
            let x = -135.0 + 90.0 * col as f64 + if row == 1 { 20.0 } else { 0.0 };
            let y = 85.0 - 85.0 * row as f64;
            let mut t = TagPlacement::new(*id, x, y, (k as f64 * 37.0) % 360.0 - 180.0);
            t.ink = if k % 2 == 0 {
                Ink::DarkBlue
            } else {
                Ink::DarkGreen
            };
            scene.tags.push(t);
        }
        scene
    }

    /// Checks the camera, placement, tags, hands and occluders.
    pub fn validate(&self) -> Result<(), SimError> {
        self.camera.validate()?;
        self.placement.validate()?;
        for t in &self.tags {
            t.validate()?;
        }
        for h in &self.hands {
            h.validate()?;
        }
        for o in &self.occluders {
            o.validate()?;
        }
        if !(self.defocus_px.is_finite() && (0.0..=20.0).contains(&self.defocus_px)) {
            return Err(SimError::BadCamera(format!(
                "defocus {} px must be 0..=20",
                self.defocus_px
            )));
        }
        self.response.validate().map_err(SimError::BadCamera)?;
        if let Some(g) = &self.gloss {
            let usable = g.peak.is_finite()
                && (0.0..=10.0).contains(&g.peak)
                && g.sigma_mm.is_finite()
                && g.sigma_mm > 0.0
                && g.center_mm.iter().all(|v| v.is_finite());
            if !usable {
                return Err(SimError::BadCamera(format!(
                    "gloss {g:?}: peak must be 0..=10, sigma positive, centre finite"
                )));
            }
        }
        if !(self.exposure_ms.is_finite() && (0.0..=1000.0).contains(&self.exposure_ms)) {
            return Err(SimError::BadCamera(format!(
                "exposure {} ms must be 0..=1000",
                self.exposure_ms
            )));
        }
        Ok(())
    }
}

/// The play area of [`Scene::board_default`], mm (x, y).
pub const BOARD_AREA_MM: [f64; 2] = [420.0, 300.0];

/// The table point seen at pixel `(u, v)`, if the ray meets the table.
pub fn pixel_on_table(
    camera: &Camera,
    placement: &CameraPlacement,
    u: f64,
    v: f64,
) -> Option<[f64; 2]> {
    let [x, y] = camera.undistort(u, v)?;
    let d = mat_vec(&placement.world_from_camera(), [x, y, 1.0]);
    let c = placement.center();
    if d[2] >= -1e-9 {
        return None;
    }
    let t = -c[2] / d[2];
    Some([c[0] + t * d[0], c[1] + t * d[1]])
}

/// Width of the table area in view along the image's middle row, mm.
pub(crate) fn view_extent(camera: &Camera, placement: &CameraPlacement) -> f64 {
    let y = camera.cy;
    match (
        pixel_on_table(camera, placement, 0.0, y),
        pixel_on_table(camera, placement, camera.width as f64 - 1.0, y),
    ) {
        (Some(a), Some(b)) => ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt(),
        _ => placement.height_mm,
    }
}

/// Whether the whole paper square of `t` projects inside the image with `margin` pixels.
pub(crate) fn paper_in_view(
    camera: &Camera,
    placement: &CameraPlacement,
    t: &TagPlacement,
    margin: f64,
) -> bool {
    let h = PAPER_HALF_FRACTION * t.size_mm;
    let pts = [
        [-h, -h],
        [h, -h],
        [h, h],
        [-h, h],
        [0.0, h],
        [0.0, -h],
        [h, 0.0],
        [-h, 0.0],
    ];
    pts.iter().all(|p| {
        let w = t.to_world([p[0], p[1], 0.0]);
        camera
            .project(placement.to_camera(w))
            .is_some_and(|[u, v]| {
                u >= margin
                    && v >= margin
                    && u <= camera.width as f64 - 1.0 - margin
                    && v <= camera.height as f64 - 1.0 - margin
            })
    })
}

/// Whether the paper squares of two flat tags come closer than `gap_mm` (separating axes).
pub fn squares_overlap(a: &TagPlacement, b: &TagPlacement, gap_mm: f64) -> bool {
    let ha = PAPER_HALF_FRACTION * a.size_mm;
    let hb = PAPER_HALF_FRACTION * b.size_mm;
    let d = [b.x_mm - a.x_mm, b.y_mm - a.y_mm];
    for theta in [
        a.theta_deg,
        a.theta_deg + 90.0,
        b.theta_deg,
        b.theta_deg + 90.0,
    ] {
        let (s, c) = theta.to_radians().sin_cos();
        let ra = ha
            * (((a.theta_deg - theta).to_radians().cos()).abs()
                + ((a.theta_deg - theta).to_radians().sin()).abs());
        let rb = hb
            * (((b.theta_deg - theta).to_radians().cos()).abs()
                + ((b.theta_deg - theta).to_radians().sin()).abs());
        if (d[0] * c + d[1] * s).abs() > ra + rb + gap_mm {
            return false;
        }
    }
    true
}
