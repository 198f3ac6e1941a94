//! Table-top textures: procedural albedo maps, generated once per (surface, seed) and sampled
//! bilinearly, so the per-pixel cost is one lookup.

use crate::rng::mix;
use crate::scene::Surface;

/// Texels per side; the map repeats every `SIDE * TEXEL_MM` mm.
const SIDE: usize = 512;
/// Texel size, mm: about a pixel at 560 mm; 512 KB of u16 texels stay in the L2 cache,
/// which matters more for speed than finer grain.
const TEXEL_MM: f32 = 1.0;
/// Albedo of texel value 65535.
const SCALE: f32 = 1.0 / 65535.0;

/// Texels per side of a storage tile: 8 x 8 texels (256 bytes) keep a bilinear lookup in one
/// or two cache lines whichever way a pixel row crosses the map.
const TILE: usize = 8;

/// Index of texel (i, j) in the tiled layout of a map `side` texels across.
#[inline]
fn at(side: usize, i: usize, j: usize) -> usize {
    ((j / TILE) * (side / TILE) + i / TILE) * (TILE * TILE) + (j % TILE) * TILE + i % TILE
}

/// A periodic albedo map of the table.
pub(crate) struct Texture {
    pub(crate) key: (Surface, u64),
    /// Texels per side (a power of two).
    side: usize,
    /// Texels per mm.
    inv_texel: f32,
    data: Vec<u16>,
    /// Box-filtered halvings of a busy surface's map (each half the side, twice the texel),
    /// so that a pixel covering many texels sees their mean, as a lens and a sensor pixel
    /// would, not one of them; empty for the plain surfaces.
    coarser: Vec<Texture>,
}

/// Halvings kept of a busy surface's map: 0.5 mm texels down to 4 mm.
const LEVELS: usize = 3;

/// Value noise on a lattice of `period` cells across the map, periodic so the map tiles.
fn value_noise(seed: u64, period: usize, x: f32, y: f32) -> f32 {
    let fx = x.floor();
    let fy = y.floor();
    let tx = x - fx;
    let ty = y - fy;
    let ix = fx as i64;
    let iy = fy as i64;
    let p = period as i64;
    let h = |i: i64, j: i64| -> f32 {
        let i = i.rem_euclid(p) as u64;
        let j = j.rem_euclid(p) as u64;
        (mix(seed ^ (i << 32) ^ j) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    };
    let sx = tx * tx * (3.0 - 2.0 * tx);
    let sy = ty * ty * (3.0 - 2.0 * ty);
    let a = h(ix, iy) + (h(ix + 1, iy) - h(ix, iy)) * sx;
    let b = h(ix, iy + 1) + (h(ix + 1, iy + 1) - h(ix, iy + 1)) * sx;
    a + (b - a) * sy
}

/// Noise in [0, 1) with `cells` lattice cells across the map, at texel (i, j).
fn noise_at(seed: u64, cells: usize, i: usize, j: usize) -> f32 {
    let k = cells as f32 / SIDE as f32;
    value_noise(seed, cells, i as f32 * k, j as f32 * k)
}

impl Texture {
    /// Generates the map of `surface` from `seed`.
    pub(crate) fn new(surface: Surface, seed: u64) -> Texture {
        if let Some(mut canvas) = crate::pattern::paint(surface, seed) {
            let mut side = crate::pattern::SIDE;
            let mut texel = crate::pattern::TEXEL_MM;
            let mut maps = Vec::with_capacity(LEVELS + 1);
            loop {
                let mut data = vec![0u16; side * side];
                for (k, a) in canvas.iter().enumerate() {
                    data[at(side, k % side, k / side)] = (a.clamp(0.0, 1.0) / SCALE).round() as u16;
                }
                maps.push(Texture {
                    key: (surface, seed),
                    side,
                    inv_texel: 1.0 / texel,
                    data,
                    coarser: Vec::new(),
                });
                if maps.len() > LEVELS {
                    break;
                }
                let half = side / 2;
                canvas = (0..half * half)
                    .map(|k| {
                        let (i, j) = (2 * (k % half), 2 * (k / half));
                        let p = |i: usize, j: usize| canvas[j * side + i];
                        0.25 * (p(i, j) + p(i + 1, j) + p(i, j + 1) + p(i + 1, j + 1))
                    })
                    .collect();
                side = half;
                texel *= 2.0;
            }
            let mut fine = maps.remove(0);
            fine.coarser = maps;
            return fine;
        }
        let mut data = vec![0f32; SIDE * SIDE];
        let s = mix(seed);
        match surface {
            Surface::Cardboard => {
                for j in 0..SIDE {
                    for i in 0..SIDE {
                        let blotch = noise_at(s, 8, i, j) - 0.5;
                        let mottle = noise_at(s ^ 1, 64, i, j) - 0.5;
                        // Fibres: fine noise stretched along x.
                        let k = 256.0 / SIDE as f32;
                        let fibre =
                            value_noise(s ^ 2, 256, i as f32 * k * 0.25, j as f32 * k * 2.0) - 0.5;
                        let grain = (mix(s ^ ((j * SIDE + i) as u64)) >> 40) as f32
                            * (1.0 / (1u64 << 24) as f32)
                            - 0.5;
                        data[at(SIDE, i, j)] = 0.40
                            * (1.0 + 0.10 * blotch + 0.08 * mottle + 0.10 * fibre + 0.04 * grain);
                    }
                }
            }
            Surface::Wood => {
                // Planks run along x, 128 mm wide, with a 3 mm dark joint.
                let plank = 128usize;
                for j in 0..SIDE {
                    let p = j / plank;
                    let tone =
                        0.30 + 0.08 * ((mix(s ^ p as u64 ^ 77) >> 40) as f32 / (1u64 << 24) as f32);
                    for i in 0..SIDE {
                        let warp = 18.0 * (noise_at(s ^ 3 ^ p as u64, 8, i, j) - 0.5)
                            + 4.0 * (noise_at(s ^ 4, 32, i, j) - 0.5);
                        let ring = ((j as f32 + warp) * (core::f32::consts::TAU / 7.0)).sin();
                        let streak = noise_at(s ^ 5, 16, i / 8, j * 4 % SIDE) - 0.5;
                        let mut a = tone * (0.86 + 0.14 * ring * ring + 0.12 * streak);
                        let in_plank = j % plank;
                        if in_plank < 3 {
                            a = 0.07;
                        }
                        data[at(SIDE, i, j)] = a;
                    }
                }
            }
            Surface::Paper => {
                for j in 0..SIDE {
                    for i in 0..SIDE {
                        let n = noise_at(s, 64, i, j) - 0.5;
                        data[at(SIDE, i, j)] = crate::scene::PAPER_ALBEDO * (1.0 + 0.02 * n);
                    }
                }
            }
            Surface::Oak
            | Surface::Walnut
            | Surface::Corrugated
            | Surface::Tablecloth
            | Surface::DarkTablecloth
            | Surface::Newspaper => unreachable!("painted by crate::pattern"),
            Surface::Dark => {
                for j in 0..SIDE {
                    for i in 0..SIDE {
                        let n = noise_at(s, 32, i, j) - 0.5;
                        data[at(SIDE, i, j)] = 0.03 * (1.0 + 0.3 * n);
                    }
                }
            }
        }
        let data = data
            .iter()
            .map(|a| (a.clamp(0.0, 1.0) / SCALE).round() as u16)
            .collect();
        Texture {
            key: (surface, seed),
            side: SIDE,
            inv_texel: 1.0 / TEXEL_MM,
            data,
            coarser: Vec::new(),
        }
    }

    /// Whether [`Texture::sample_filtered`] has coarser maps to blend (the busy surfaces).
    #[inline]
    pub(crate) fn filtered(&self) -> bool {
        !self.coarser.is_empty()
    }

    /// Albedo at table point (x, y) mm averaged over about `footprint_mm` (a pixel's extent
    /// on the table): the two maps whose texels bracket the footprint, blended.
    #[inline]
    pub(crate) fn sample_filtered(&self, x: f32, y: f32, footprint_mm: f32) -> f32 {
        let lod = (footprint_mm * self.inv_texel).max(1.0).log2();
        let lod = lod.min(self.coarser.len() as f32);
        let l0 = lod as usize;
        let f = lod - l0 as f32;
        let level = |l: usize| if l == 0 { self } else { &self.coarser[l - 1] };
        let a = level(l0).sample(x, y);
        if f < 1e-3 || l0 >= self.coarser.len() {
            return a;
        }
        a + (level(l0 + 1).sample(x, y) - a) * f
    }

    /// Albedo at table point (x, y) mm, bilinear, repeating.
    #[inline]
    pub(crate) fn sample(&self, x: f32, y: f32) -> f32 {
        let fx = x * self.inv_texel;
        let fy = y * self.inv_texel;
        // Truncate and fix up instead of floor(): without SSE4.1, floor() is a libm call.
        let xi = fx as i64 - (fx < 0.0) as i64;
        let yi = fy as i64 - (fy < 0.0) as i64;
        let ax = fx - xi as f32;
        let ay = fy - yi as f32;
        let m = self.side as i64 - 1;
        let i0 = (xi & m) as usize;
        let j0 = (yi & m) as usize;
        let i1 = (i0 + 1) & m as usize;
        let j1 = (j0 + 1) & m as usize;
        let d = &self.data;
        let side = self.side;
        let g = |i, j| d[at(side, i, j)] as f32 * SCALE;
        let (p00, p10, p01, p11) = (g(i0, j0), g(i1, j0), g(i0, j1), g(i1, j1));
        let top = p00 + (p10 - p00) * ax;
        let bot = p01 + (p11 - p01) * ax;
        top + (bot - top) * ay
    }
}
