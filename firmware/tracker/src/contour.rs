//! Border following: binary image in, outer borders and holes with parent links out.
//!
//! Suzuki and Abe's algorithm (1985), the one behind OpenCV's `findContours`, in
//! 8-connectivity. Every border is traced, so the marks it leaves stay correct, but only
//! borders that can matter are recorded: outer borders large enough to hold a tag keep their
//! points in a fixed arena, and holes directly inside a recorded outer border keep their area,
//! centroid and box (the orientation slot is one of them). Holes of tag size inside an outer
//! border too large to record are kept the same way, without a parent: the interior of a tag
//! whose border has joined the table, for the detector's second chance. The raster scan visits only the
//! ends of ink runs, found from the packed bits: a run's interior can start no border, and
//! every border label it could hold belongs to the same component as the run's ends.

use crate::storage::{check_frame, Buf, BufferId, List, Sizes, StorageError};
use crate::threshold::BinaryImage;

/// Index of a recorded border in [`Contours::borders`].
pub type BorderId = u32;

/// Marks "no border" in parent links.
pub const NONE: BorderId = u32::MAX;

/// A recorded border.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Border {
    /// `true` for a hole (paper inside ink), `false` for an outer border of an ink region.
    pub is_hole: bool,
    /// The enclosing recorded border, or [`NONE`].
    pub parent: BorderId,
    /// First point in [`Contours::points`] (outer borders and broken rings).
    pub start: u32,
    /// Number of points stored: 0 for holes other than broken rings (see
    /// [`ContourParams::ring_points`]), or when the arena ran out.
    pub len: u32,
    /// Number of border pixels visited by the trace.
    pub perimeter: u32,
    /// Area enclosed by the chain of pixel centres, in square pixels (always >= 0).
    pub area: f32,
    /// Centroid of the border pixels.
    pub centroid: [f32; 2],
    /// Bounding box: min x, min y, max x, max y.
    pub bbox: [u16; 4],
}

/// What happened to every border, recorded or not (Suzuki-Abe needs all parents); opaque,
/// named only to give [`ContourStorage::traces`] its memory.
#[derive(Debug, Clone, Copy)]
pub struct Trace {
    is_hole: bool,
    /// Parent in the NBD numbering (0 = the frame).
    parent: u32,
    /// Recorded index or NONE.
    record: BorderId,
    /// An outer border with more pixels than [`ContourParams::max_outer_perimeter`].
    big: bool,
}

/// Which borders to record.
#[derive(Debug, Clone, Copy)]
pub struct ContourParams {
    /// Outer borders with fewer border pixels are traced but not recorded.
    pub min_outer_perimeter: u32,
    /// Outer borders with more border pixels are traced but not recorded.
    pub max_outer_perimeter: u32,
    /// Holes directly inside such a large outer border are recorded (without a parent, as
    /// [`NONE`]) from this many border pixels: a tag whose border has joined a dark table
    /// through a broken quiet zone still shows its interior as a hole there. `u32::MAX`
    /// records none of them.
    pub min_loose_hole_perimeter: u32,
    /// Points the frame's broken rings may keep in all: a recorded loose hole that is thin
    /// ([`RING_THIN`]) and at least twice as long as the shortest outer border recorded
    /// keeps its points, as an outer border does, while they fit. On a table darker than
    /// paper, a pen or a dark card across a tag's quiet zone joins the tag to the table, and
    /// the tag's outline is left only as the inner side of the broken zone: that hole's
    /// border. 0 keeps none.
    pub ring_points: u32,
}

/// A loose hole's area over its border's length squared, for a broken ring: a solid
/// square's is 1/16, a ring's a few thousandths (0.008-0.014 for the 5 mm quiet zone of the
/// tuning frames' tags; 0.025 holds zones of up to 10 mm).
pub const RING_THIN: [f32; 2] = [0.004, 0.025];

/// The border-following stage's memory; each buffer needs [`Sizes::len`] of its
/// [`BufferId`].
#[derive(Debug)]
pub struct ContourStorage<'a> {
    /// [`BufferId::Labels`].
    pub labels: Buf<'a, i32>,
    /// [`BufferId::Dirty`].
    pub dirty: Buf<'a, u32>,
    /// [`BufferId::Traces`].
    pub traces: List<'a, Trace>,
    /// [`BufferId::Borders`].
    pub borders: List<'a, Border>,
    /// [`BufferId::ContourPoints`].
    pub points: Buf<'a, [u16; 2]>,
}

impl ContourStorage<'_> {
    /// Items buffer `b` needs for `sizes`; 0 for the buffers of other stages.
    pub const fn len(sizes: &Sizes, b: BufferId) -> usize {
        let (w, h) = (sizes.width, sizes.height);
        match b {
            BufferId::Labels | BufferId::Dirty => w * h,
            BufferId::Traces => {
                // Each traced border starts at a pixel no other border starts at; a quarter
                // of the pixels is far more than a real frame traces.
                let t = w * h / 4;
                if t < 1024 {
                    1024
                } else if t > 1 << 20 {
                    1 << 20
                } else {
                    t
                }
            }
            BufferId::Borders => sizes.max_contours,
            BufferId::ContourPoints => sizes.max_contour_points,
            _ => 0,
        }
    }
}

#[cfg(feature = "alloc")]
impl ContourStorage<'static> {
    /// Every buffer of `sizes` in its own allocation, made once.
    pub fn boxed(sizes: &Sizes) -> Result<Self, StorageError> {
        Ok(ContourStorage {
            labels: Buf::filled(
                BufferId::Labels,
                ContourStorage::len(sizes, BufferId::Labels),
                0,
            )?,
            dirty: Buf::filled(
                BufferId::Dirty,
                ContourStorage::len(sizes, BufferId::Dirty),
                0,
            )?,
            traces: List::with_capacity(
                BufferId::Traces,
                ContourStorage::len(sizes, BufferId::Traces),
            )?,
            borders: List::with_capacity(
                BufferId::Borders,
                ContourStorage::len(sizes, BufferId::Borders),
            )?,
            points: Buf::filled(
                BufferId::ContourPoints,
                ContourStorage::len(sizes, BufferId::ContourPoints),
                [0; 2],
            )?,
        })
    }
}

/// The border-following stage and its results for the last frame.
#[derive(Debug)]
pub struct Contours<'a> {
    width: usize,
    height: usize,
    labels: Buf<'a, i32>,
    /// Pixels given a label this frame (the first `dirty_len`), so the next frame clears
    /// only those.
    dirty: Buf<'a, u32>,
    dirty_len: usize,
    traces: List<'a, Trace>,
    borders: List<'a, Border>,
    /// The point arena: the first `points_len` are in use.
    points: Buf<'a, [u16; 2]>,
    points_len: usize,
    max_points: usize,
    max_borders: usize,
    max_traces: usize,
    truncated: bool,
    points_full: bool,
    /// Points kept by broken rings this frame (see [`ContourParams::ring_points`]).
    ring_points: u32,
}

/// Neighbour offsets, counter-clockwise on screen (rows grow downward): E, NE, N, NW, W, SW, S, SE.
const DX: [i32; 8] = [1, 1, 0, -1, -1, -1, 0, 1];
const DY: [i32; 8] = [0, -1, -1, -1, 0, 1, 1, 1];

/// Sizes of the contour buffers for one frame size and limits.
fn contour_sizes(width: usize, height: usize, max_points: usize, max_borders: usize) -> Sizes {
    Sizes {
        width,
        height,
        max_tags: 0,
        max_contour_points: max_points,
        max_contours: max_borders,
        max_tracks: 0,
    }
}

#[cfg(feature = "alloc")]
impl Contours<'static> {
    /// [`Contours::new`] with its storage allocated once, here.
    pub fn boxed(
        width: usize,
        height: usize,
        max_points: usize,
        max_borders: usize,
    ) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let storage =
            ContourStorage::boxed(&contour_sizes(width, height, max_points, max_borders))?;
        Contours::new(width, height, max_points, max_borders, storage)
    }
}

impl<'a> Contours<'a> {
    /// The stage for `width` x `height` frames holding at most `max_points` recorded points
    /// and `max_borders` recorded borders, in `storage`; checks the frame size and every
    /// buffer's length.
    pub fn new(
        width: usize,
        height: usize,
        max_points: usize,
        max_borders: usize,
        storage: ContourStorage<'a>,
    ) -> Result<Self, StorageError> {
        check_frame(width, height)?;
        let sizes = contour_sizes(width, height, max_points, max_borders);
        let max_traces = ContourStorage::len(&sizes, BufferId::Traces);
        let s = storage;
        let mut labels = s.labels.fit(
            BufferId::Labels,
            ContourStorage::len(&sizes, BufferId::Labels),
        )?;
        labels.fill(0);
        Ok(Contours {
            width,
            height,
            labels,
            dirty: s.dirty.fit(
                BufferId::Dirty,
                ContourStorage::len(&sizes, BufferId::Dirty),
            )?,
            dirty_len: 0,
            traces: s.traces.fit(BufferId::Traces, max_traces)?,
            borders: s.borders.fit(BufferId::Borders, max_borders)?,
            points: s.points.fit(BufferId::ContourPoints, max_points)?,
            points_len: 0,
            max_points,
            max_borders,
            max_traces,
            truncated: false,
            points_full: false,
            ring_points: 0,
        })
    }

    /// Recorded borders of the last frame, in raster order of their first pixel.
    pub fn borders(&self) -> &[Border] {
        &self.borders
    }

    /// Points of a recorded outer border, in tracing order (integer pixel coordinates).
    pub fn points(&self, b: &Border) -> &[[u16; 2]] {
        &self.points[b.start as usize..(b.start + b.len) as usize]
    }

    /// Whether a limit (points, borders or traces) was hit in the last frame.
    pub fn truncated(&self) -> bool {
        self.truncated
    }

    /// Whether the point arena (`max_points`) was the limit hit in the last frame.
    pub fn points_full(&self) -> bool {
        self.points_full
    }

    /// Border pixels labelled in the last frame (each once, however many borders pass
    /// through it): the tracer's work.
    pub fn labelled(&self) -> usize {
        self.dirty_len
    }

    /// Number of borders traced (recorded or not) in the last frame.
    pub fn traced(&self) -> usize {
        self.traces.len()
    }

    /// Sets a label, remembering the pixel for the next frame's clearing.
    #[inline]
    fn mark(&mut self, i: usize, label: i32) {
        if self.labels[i] == 0 {
            // A pixel is listed once, when its label leaves 0, and the list holds one
            // entry per pixel: there is always room.
            if let Some(slot) = self.dirty.get_mut(self.dirty_len) {
                *slot = i as u32;
                self.dirty_len += 1;
            }
        }
        self.labels[i] = label;
    }

    /// Traces every border of `bin` (which must have the size this stage was built for).
    pub fn run(&mut self, bin: &BinaryImage<'_>, params: &ContourParams) {
        for &i in &self.dirty[..self.dirty_len] {
            self.labels[i as usize] = 0;
        }
        self.dirty_len = 0;
        self.traces.clear();
        self.borders.clear();
        self.points_len = 0;
        self.truncated = false;
        self.points_full = false;
        self.ring_points = 0;
        let w = self.width;
        let wpr = bin.words_per_row();
        for y in 0..self.height {
            let row = bin.row(y);
            let mut lnbd: u32 = 0; // 0 = the frame
            for wi in 0..wpr {
                let cur = row[wi];
                if cur == 0 {
                    continue;
                }
                let prev_hi = if wi > 0 { row[wi - 1] >> 63 } else { 0 };
                let next_lo = if wi + 1 < wpr { row[wi + 1] & 1 } else { 0 };
                let left = (cur << 1) | prev_hi; // bit x: pixel x-1
                let right = (cur >> 1) | (next_lo << 63); // bit x: pixel x+1
                let mut ends = (cur & !left) | (cur & !right);
                while ends != 0 {
                    let bit = ends.trailing_zeros() as usize;
                    ends &= ends - 1;
                    let x = wi * 64 + bit;
                    if x >= w {
                        break;
                    }
                    // (x, y) is ink: its value f is its label, or 1 while it has none.
                    let i = y * w + x;
                    let l = self.labels[i];
                    if l < 0 {
                        // Traced, and the right end of its border: no border starts here.
                        lnbd = l.unsigned_abs() - 1;
                        continue;
                    }
                    let is_left_end = (cur & !left) >> bit & 1 == 1;
                    let is_right_end = (cur & !right) >> bit & 1 == 1;
                    if is_left_end && l == 0 {
                        // f = 1 with paper to the west: an outer border.
                        self.trace(bin, x as i32, y as i32, false, 4, lnbd, params);
                    } else if is_right_end {
                        // f >= 1 with paper to the east: a hole border.
                        if l > 0 {
                            lnbd = l as u32 - 1;
                        }
                        self.trace(bin, x as i32, y as i32, true, 0, lnbd, params);
                    }
                    let l = self.labels[i];
                    if l != 0 {
                        lnbd = l.unsigned_abs() - 1;
                    }
                }
            }
        }
    }

    /// Labels are NBD + 1 so that NBD 0 can stand for the frame and 1 stays "unvisited ink".
    #[allow(clippy::too_many_arguments)]
    fn trace(
        &mut self,
        bin: &BinaryImage,
        x0: i32,
        y0: i32,
        is_hole: bool,
        dir0: usize,
        lnbd: u32,
        params: &ContourParams,
    ) {
        if self.traces.len() >= self.max_traces {
            self.truncated = true;
            // Still mark the start so the scan does not restart here forever.
            self.mark(
                y0 as usize * self.width + x0 as usize,
                -1 - (self.max_traces as i32),
            );
            return;
        }
        let nbd = self.traces.len() as u32 + 1;
        let label = nbd as i32 + 1;
        // Parent from the type of the last border met on this row (Suzuki-Abe, table 1).
        let parent = if lnbd == 0 {
            0
        } else {
            let b = self.traces[lnbd as usize - 1];
            if b.is_hole == is_hole {
                b.parent
            } else {
                lnbd
            }
        };
        let (parent_record, parent_big) = if parent == 0 {
            (NONE, false)
        } else {
            let p = self.traces[parent as usize - 1];
            (p.record, p.big)
        };
        // Room was checked above (`max_traces` is the list's capacity).
        let _ = self.traces.push(Trace {
            is_hole,
            parent,
            record: NONE,
            big: false,
        });

        // Candidates to record: outer borders, and holes directly inside a recorded outer one
        // (or inside a large one, see `min_loose_hole_perimeter`).
        let loose = is_hole
            && parent_record == NONE
            && parent_big
            && params.min_loose_hole_perimeter != u32::MAX;
        // A loose hole may be a broken ring: its points are kept while they are followed,
        // then dropped unless it is one (below).
        let ring_room = params.ring_points.saturating_sub(self.ring_points);
        let want_points = !is_hole || (loose && ring_room > 0);
        let want_record = !is_hole || parent_record != NONE || loose;
        let pstart = self.points_len;
        // (3.1) Clockwise from the zero neighbour, look for a nonzero pixel. Labels are only
        // ever set on ink pixels, so a pixel is nonzero (in Suzuki-Abe's sense) exactly
        // where the binary image has ink: the searches read the packed bits alone, eight
        // neighbours at a time.
        let m0 = neighbours(bin, self.width, self.height, x0, y0);
        let d1 = if m0 == 0 {
            None
        } else {
            // Bit j of the rotated mask is direction (dir0 - j) mod 8.
            let rev = m0.reverse_bits().rotate_left(dir0 as u32 + 1);
            Some((dir0 + 8 - rev.trailing_zeros() as usize) % 8)
        };
        let mut f = Follower {
            bin,
            width: self.width,
            height: self.height,
            labels: &mut self.labels,
            dirty: &mut self.dirty,
            dirty_len: self.dirty_len,
            points: &mut self.points,
            points_len: self.points_len,
            // Points are kept up to the arena's end and up to `max_outer_perimeter` of them
            // (a ring's, up to what is left of the rings' share).
            points_end: self
                .max_points
                .min(self.points_len.saturating_add(if is_hole {
                    ring_room as usize
                } else {
                    params.max_outer_perimeter as usize
                })),
            label,
            perim: 0,
            sums: Sums::default(),
            truncated: false,
            win: [0; 3],
            win_k: usize::MAX,
        };
        // Sums while following for a recorded hole, from the points afterwards for an outer
        // border.
        match (want_record, is_hole, want_points) {
            (false, _, _) => f.follow::<false, false>(x0, y0, d1),
            (true, true, false) => f.follow::<true, false>(x0, y0, d1),
            (true, true, true) => f.follow::<true, true>(x0, y0, d1),
            (true, false, _) => f.follow::<false, true>(x0, y0, d1),
        }
        let Follower {
            dirty_len,
            points_len,
            perim: perimeter,
            mut sums,
            truncated,
            ..
        } = f;
        self.dirty_len = dirty_len;
        self.points_len = points_len;
        self.truncated |= truncated;
        // An outer border's points were stored and counted, not summed: every point was
        // kept unless the arena ran out (a border longer than `max_outer_perimeter` is not
        // recorded whatever its points), and a kept border's sums come from them.
        let arena_full = !is_hole
            && points_len - pstart < perimeter as usize
            && perimeter <= params.max_outer_perimeter;
        let keep_outer = !is_hole
            && perimeter >= params.min_outer_perimeter
            && perimeter <= params.max_outer_perimeter
            && !arena_full;
        if keep_outer {
            sums.add_chain(&self.points[pstart..points_len]);
        }
        let Sums { area2, sx, sy, .. } = sums;
        // Pixel coordinates fit u16 (frames are at most MAX_SIDE a side).
        let bbox = [
            sums.x_min as u16,
            sums.y_min as u16,
            sums.x_max as u16,
            sums.y_max as u16,
        ];
        let per = perimeter.max(1) as f32;
        let keep_ring = want_points
            && is_hole
            && points_len - pstart == perimeter as usize
            && perimeter
                >= params
                    .min_loose_hole_perimeter
                    .max(2 * params.min_outer_perimeter)
            && (RING_THIN[0]..=RING_THIN[1]).contains(&((area2 as f32 * 0.5).abs() / (per * per)))
            && self.borders.len() < self.max_borders;
        if keep_ring {
            self.ring_points += perimeter;
        } else if !keep_outer {
            self.points_len = pstart;
        }
        if !is_hole && perimeter > params.max_outer_perimeter {
            if let Some(t) = self.traces.last_mut() {
                t.big = true;
            }
        }
        let want_record = want_record && !(loose && perimeter < params.min_loose_hole_perimeter);
        if arena_full {
            self.truncated = true;
            self.points_full = true;
        }
        if (keep_outer || (is_hole && want_record)) && self.borders.len() < self.max_borders {
            let n = perimeter.max(1) as f32;
            let rec = self.borders.len() as BorderId;
            // Room checked above (`max_borders` is the list's capacity).
            let _ = self.borders.push(Border {
                is_hole,
                parent: parent_record,
                start: pstart as u32,
                len: if keep_outer || keep_ring {
                    (self.points_len - pstart) as u32
                } else {
                    0
                },
                perimeter,
                area: (area2 as f32 * 0.5).abs(),
                centroid: [sx as f32 / n, sy as f32 / n],
                bbox,
            });
            if let Some(t) = self.traces.last_mut() {
                t.record = rec;
            }
        } else if keep_outer || (is_hole && want_record) {
            self.truncated = true;
            if !is_hole {
                self.points_len = pstart;
            }
        }
    }
}

/// Running sums over a border's pixels.
#[derive(Debug, Clone, Copy)]
struct Sums {
    area2: i64,
    sx: i64,
    sy: i64,
    /// Bounding box: min x, min y, max x, max y (kept apart, as plain integers).
    x_min: i32,
    y_min: i32,
    x_max: i32,
    y_max: i32,
}

impl Default for Sums {
    fn default() -> Self {
        Sums {
            area2: 0,
            sx: 0,
            sy: 0,
            x_min: u16::MAX as i32,
            y_min: u16::MAX as i32,
            x_max: 0,
            y_max: 0,
        }
    }
}

impl Sums {
    /// Adds border pixel (x, y), reached from (px, py).
    #[inline(always)]
    fn add(&mut self, x: i32, y: i32, px: i32, py: i32) {
        self.area2 += (px as i64) * (y as i64) - (x as i64) * (py as i64);
        self.sx += x as i64;
        self.sy += y as i64;
        self.x_min = self.x_min.min(x);
        self.y_min = self.y_min.min(y);
        self.x_max = self.x_max.max(x);
        self.y_max = self.y_max.max(y);
    }

    /// Adds a closed chain of border pixels, in tracing order (the last joins the first).
    fn add_chain(&mut self, chain: &[[u16; 2]]) {
        let Some(&last) = chain.last() else {
            return;
        };
        let (mut px, mut py) = (last[0] as i64, last[1] as i64);
        for &[x, y] in chain {
            let (x, y) = (x as i64, y as i64);
            self.area2 += px * y - x * py;
            self.sx += x;
            self.sy += y;
            self.x_min = self.x_min.min(x as i32);
            self.y_min = self.y_min.min(y as i32);
            self.x_max = self.x_max.max(x as i32);
            self.y_max = self.y_max.max(y as i32);
            (px, py) = (x, y);
        }
    }
}

/// One border follow's state, apart from the stage so that it lives in registers.
struct Follower<'b, 's> {
    bin: &'b BinaryImage<'b>,
    width: usize,
    height: usize,
    labels: &'s mut [i32],
    dirty: &'s mut [u32],
    dirty_len: usize,
    points: &'s mut [[u16; 2]],
    points_len: usize,
    /// Points are stored while `points_len` is below this.
    points_end: usize,
    label: i32,
    /// Border pixels visited.
    perim: u32,
    /// Running sums, for a recorded hole (an outer border's are taken from its points).
    sums: Sums,
    truncated: bool,
    /// Words `win_k - words_per_row`, `win_k` and `win_k + words_per_row` of the image, kept
    /// from the last step (`usize::MAX`: none yet), so that a step along a row reads none.
    win: [u64; 3],
    win_k: usize,
}

impl Follower<'_, '_> {
    /// [`neighbours`], from the three words kept from the last step when the pixel is inside
    /// the frame and its three columns inside one word.
    #[inline(always)]
    fn neighbours(&mut self, x: i32, y: i32) -> u8 {
        let Some((k, sh)) = packed_at(self.bin, self.width, self.height, x, y) else {
            return neighbours(self.bin, self.width, self.height, x, y);
        };
        if k != self.win_k {
            self.win = rows_at(self.bin, k);
            self.win_k = k;
        }
        mask_at(self.win, sh)
    }

    /// Marks border pixel `i`: `-label` when east was examined and zero, else `label` if it
    /// had none; remembers a newly labelled pixel for the next frame's clearing.
    #[inline(always)]
    fn mark(&mut self, i: usize, east_zero: bool) {
        let Some(l) = self.labels.get_mut(i) else {
            return;
        };
        if *l == 0 {
            // A pixel is listed once, when its label leaves 0, and the list holds one
            // entry per pixel: there is always room.
            if let Some(slot) = self.dirty.get_mut(self.dirty_len) {
                *slot = i as u32;
                self.dirty_len += 1;
            }
            *l = if east_zero { -self.label } else { self.label };
        } else if east_zero {
            *l = -self.label;
        }
    }

    /// Visits border pixel (x, y), reached from (px, py): counts it, and stores its point
    /// (`POINTS`), adds it to the sums (`SUMS`), or both.
    #[inline(always)]
    fn visit<const SUMS: bool, const POINTS: bool>(&mut self, x: i32, y: i32, px: i32, py: i32) {
        self.perim += 1;
        if POINTS && self.points_len < self.points_end {
            if let Some(p) = self.points.get_mut(self.points_len) {
                *p = [x as u16, y as u16];
                self.points_len += 1;
            }
        }
        if SUMS {
            self.sums.add(x, y, px, py);
        }
    }

    /// Steps (3.2) to (3.5) from (x0, y0), whose first nonzero neighbour is in direction
    /// `d1` (`None`: an isolated pixel). `SUMS`: keep the sums; `POINTS`: the points (an
    /// outer border's sums are taken from them afterwards).
    #[inline(always)]
    fn follow<const SUMS: bool, const POINTS: bool>(
        &mut self,
        x0: i32,
        y0: i32,
        d1: Option<usize>,
    ) {
        let w = self.width;
        let idx0 = y0 as usize * w + x0 as usize;
        let Some(d1) = d1 else {
            // An isolated pixel.
            self.mark(idx0, true);
            self.visit::<SUMS, POINTS>(x0, y0, x0, y0);
            return;
        };
        // Index offset of each direction.
        let off: [isize; 8] =
            core::array::from_fn(|d| DY[d] as isize * w as isize + DX[d] as isize);
        let (x1, y1) = (x0 + DX[d1], y0 + DY[d1]);
        let idx1 = y1 as usize * w + x1 as usize;
        let (mut x2, mut y2) = (x1, y1);
        let (mut x3, mut y3) = (x0, y0);
        let mut i3 = idx0;
        // Direction from (x3, y3) to (x2, y2).
        let mut dprev = d1;
        let mut guard = 4 * self.width * self.height + 16;
        loop {
            // (3.3) Counter-clockwise around (x3, y3), starting after (x2, y2): the first
            // ink neighbour, and whether east was examined (and zero) before it.
            let m = self.neighbours(x3, y3);
            let next = FOLLOW[(dprev % 8) * 256 + m as usize];
            let d4 = (next & 7) as usize;
            // (3.4) Mark the pixel.
            self.mark(i3, next & 8 != 0);
            self.visit::<SUMS, POINTS>(x3, y3, x2, y2);
            let i4 = i3.wrapping_add_signed(off[d4]);
            // (3.5) Back at the start, about to repeat the first move: done.
            if i4 == idx0 && i3 == idx1 {
                break;
            }
            x2 = x3;
            y2 = y3;
            x3 += DX[d4];
            y3 += DY[d4];
            i3 = i4;
            dprev = (d4 + 4) % 8;
            guard -= 1;
            if guard == 0 {
                self.truncated = true;
                break;
            }
        }
    }
}

/// A border followed from one of its pixels without marking anything ([`probe`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Probe {
    /// Bounding box of its pixels: min x, min y, max x, max y.
    pub bbox: [u16; 4],
    /// Twice the signed area its chain encloses: negative for a component's outer border,
    /// positive for a hole's (0 for a line).
    pub area2: i64,
    /// Steps taken round it.
    pub steps: u32,
}

/// Follows the border through ink pixel (x, y) of `bin` that runs along its paper neighbour
/// in direction `dir0` ([`DX`], [`DY`]: 4 is west, 2 north) as [`Contours::run`] follows a
/// border from its first pixel, marking nothing; `None` when (x, y) is not ink with paper
/// there, or the border is longer than `max_steps`. The same border followed from any of
/// its pixels has the same box and area. `on_pixel` is told each pixel stepped on.
pub fn probe<F: FnMut(i32, i32)>(
    bin: &BinaryImage<'_>,
    x: i32,
    y: i32,
    dir0: usize,
    max_steps: u32,
    mut on_pixel: F,
) -> Option<Probe> {
    let (w, h) = (bin.width(), bin.height());
    let dir0 = dir0 % 8;
    if !bin.get(x as isize, y as isize) || bin.get((x + DX[dir0]) as isize, (y + DY[dir0]) as isize)
    {
        return None;
    }
    let mut sums = Sums::default();
    let m0 = neighbours(bin, w, h, x, y);
    if m0 == 0 {
        on_pixel(x, y);
        return Some(Probe {
            bbox: [x as u16, y as u16, x as u16, y as u16],
            area2: 0,
            steps: 1,
        });
    }
    let rev = m0.reverse_bits().rotate_left(dir0 as u32 + 1);
    let d1 = (dir0 + 8 - rev.trailing_zeros() as usize) % 8;
    let (x1, y1) = (x + DX[d1], y + DY[d1]);
    let (mut x2, mut y2) = (x1, y1);
    let (mut x3, mut y3) = (x, y);
    let mut dprev = d1;
    let mut steps = 0u32;
    loop {
        let m = neighbours(bin, w, h, x3, y3);
        let d4 = (FOLLOW[(dprev % 8) * 256 + m as usize] & 7) as usize;
        sums.add(x3, y3, x2, y2);
        on_pixel(x3, y3);
        steps += 1;
        let (x4, y4) = (x3 + DX[d4], y3 + DY[d4]);
        if x4 == x && y4 == y && x3 == x1 && y3 == y1 {
            break;
        }
        if steps >= max_steps {
            return None;
        }
        (x2, y2) = (x3, y3);
        (x3, y3) = (x4, y4);
        dprev = (d4 + 4) % 8;
    }
    Some(Probe {
        bbox: [
            sums.x_min as u16,
            sums.y_min as u16,
            sums.x_max as u16,
            sums.y_max as u16,
        ],
        area2: sums.area2,
        steps,
    })
}

/// The ink bits of the eight neighbours of (x, y), bit d for direction d ([`DX`],
/// [`DY`]); pixels outside the frame are paper.
#[inline(always)]
fn neighbours(bin: &BinaryImage<'_>, width: usize, height: usize, x: i32, y: i32) -> u8 {
    if let Some((k, sh)) = packed_at(bin, width, height, x, y) {
        return mask_at(rows_at(bin, k), sh);
    }
    let (w, h) = (width as i32, height as i32);
    let (wi, b) = (x as usize / 64, x as usize % 64);
    // Bits 0, 1, 2: pixels x - 1, x, x + 1 of row `yy`.
    let three = |yy: i32| -> u32 {
        if yy < 0 || yy >= h {
            return 0;
        }
        let row = bin.row(yy as usize);
        let cur = row[wi];
        let mut t = if b == 0 {
            ((cur << 1) as u32 & 0b110) | (wi.checked_sub(1).map_or(0, |p| (row[p] >> 63) as u32))
        } else {
            (cur >> (b - 1)) as u32 & 0b111
        };
        if b == 63 {
            t |= row.get(wi + 1).map_or(0, |&n| (n as u32 & 1) << 2);
        }
        if x + 1 >= w {
            t &= 0b011;
        }
        t
    };
    let idx = three(y - 1) | three(y) << 3 | three(y + 1) << 6;
    NEIGHBOURS[idx as usize]
}

/// Where pixels x - 1 ..= x + 1 of (x, y)'s rows lie when (x, y) is inside the frame's edge
/// and they run into no next word (two bit positions in 64): word `k` of the image (row
/// y's; rows y - 1 and y + 1 one row either side) and the bit `sh` they start at.
#[inline(always)]
fn packed_at(
    bin: &BinaryImage<'_>,
    width: usize,
    height: usize,
    x: i32,
    y: i32,
) -> Option<(usize, u32)> {
    let inner_w = width.saturating_sub(2) as u32;
    let inner_h = height.saturating_sub(2) as u32;
    if ((x - 1) as u32) >= inner_w || ((y - 1) as u32) >= inner_h {
        return None;
    }
    let s = (x - 1) as usize;
    let sh = (s % 64) as u32;
    let k = y as usize * bin.words_per_row() + s / 64;
    (sh <= 61).then_some((k, sh))
}

/// Words `k - words_per_row`, `k` and `k + words_per_row` of the image (0 past its ends;
/// [`packed_at`]'s `k` always has both rows).
#[inline(always)]
fn rows_at(bin: &BinaryImage<'_>, k: usize) -> [u64; 3] {
    let (words, wpr) = (bin.words(), bin.words_per_row());
    let at = |i: Option<usize>| i.and_then(|i| words.get(i)).copied().unwrap_or(0);
    [at(k.checked_sub(wpr)), at(Some(k)), at(Some(k + wpr))]
}

/// The neighbour mask of a pixel whose three columns start at bit `sh` of `rows` (the words
/// of the rows above, at and below it).
#[inline(always)]
fn mask_at(rows: [u64; 3], sh: u32) -> u8 {
    let at = |v: u64| (v >> sh) as usize & 0b111;
    NEIGHBOURS[at(rows[0]) | at(rows[1]) << 3 | at(rows[2]) << 6]
}

/// The step of the border follower (3.3) for each direction back (`dprev`, times 256) and
/// neighbour mask: counter-clockwise from the neighbour after `dprev`, the first ink one's
/// direction (bits 0..3) and whether east was examined and zero before it (bit 3). The
/// neighbour at `dprev` is ink, so some bit of the mask is set.
const FOLLOW: [u8; 8 * 256] = {
    let mut t = [0u8; 8 * 256];
    let mut dprev = 0;
    while dprev < 8 {
        let mut m = 1;
        while m < 256 {
            let mut k = 1;
            let mut east_zero = 0;
            while k <= 8 {
                let d = (dprev + k) % 8;
                if (m >> d) & 1 == 1 {
                    t[dprev * 256 + m] = d as u8 | east_zero;
                    break;
                }
                if d == 0 {
                    east_zero = 8;
                }
                k += 1;
            }
            m += 1;
        }
        dprev += 1;
    }
    t
};

/// Bit `k` of `i`.
const fn bit(i: usize, k: usize) -> u8 {
    ((i >> k) & 1) as u8
}

/// The neighbour mask (bit d for direction d) of a 3 x 3 window given as three rows of
/// three bits (bit 0 = x - 1), the row above in bits 0..3, the pixel's in 3..6, below in 6..9.
const NEIGHBOURS: [u8; 512] = {
    let mut t = [0u8; 512];
    let mut i = 0;
    while i < 512 {
        t[i] = bit(i, 5)
            | bit(i, 2) << 1
            | bit(i, 1) << 2
            | bit(i, 0) << 3
            | bit(i, 3) << 4
            | bit(i, 6) << 5
            | bit(i, 7) << 6
            | bit(i, 8) << 7;
        i += 1;
    }
    t
};

#[cfg(test)]
mod tests {
    use super::*;

    use std::vec::Vec;

    fn image(w: usize, h: usize, f: impl Fn(usize, usize) -> bool) -> BinaryImage<'static> {
        let mut b = BinaryImage::boxed(w, h).unwrap();
        for y in 0..h {
            for x in 0..w {
                b.set(x, y, f(x, y));
            }
        }
        b
    }

    const ALL: ContourParams = ContourParams {
        min_outer_perimeter: 1,
        max_outer_perimeter: u32::MAX,
        min_loose_hole_perimeter: u32::MAX,
        ring_points: 0,
    };

    #[test]
    fn square_with_hole_gives_outer_and_child_hole() {
        // A 30x30 ink square at (10,10) with a 10x10 paper hole at (20,20), across a word edge.
        let b = image(100, 60, |x, y| {
            let sq = (50..80).contains(&x) && (10..40).contains(&y);
            let hole = (60..70).contains(&x) && (20..30).contains(&y);
            sq && !hole
        });
        let mut c = Contours::boxed(100, 60, 10_000, 100).unwrap();
        c.run(&b, &ALL);
        let bs = c.borders();
        assert_eq!(bs.len(), 2, "{bs:?}");
        assert!(!bs[0].is_hole && bs[1].is_hole);
        assert_eq!(bs[1].parent, 0);
        assert_eq!(bs[0].parent, NONE);
        // The outer chain runs through the 116 edge pixels of a 30x30 square.
        assert_eq!(bs[0].perimeter, 116);
        assert_eq!(bs[0].len, 116);
        assert!((bs[0].area - 29.0 * 29.0).abs() < 0.5, "{}", bs[0].area);
        // The hole chain runs through the ink pixels around it, corners cut (8-connectivity).
        assert!((bs[1].area - 119.0).abs() < 0.5, "{}", bs[1].area);
        assert_eq!(bs[0].bbox, [50, 10, 79, 39]);
        assert!(!c.truncated());
    }

    #[test]
    fn a_broken_ring_keeps_its_points_through_the_square_inside_it() {
        // Ink everywhere (a dark table) but a paper ring, x and y in 20..60 less 26..54,
        // around an ink square; an ink bar across the ring joins square and table. A second,
        // solid paper square (70..100) is a hole of its own.
        let b = image(120, 80, |x, y| {
            let ring = (20..60).contains(&x)
                && (20..60).contains(&y)
                && !((26..54).contains(&x) && (26..54).contains(&y));
            let bar = x + y >= 100 && x + y <= 103;
            let solid = (70..100).contains(&x) && (20..50).contains(&y);
            !(ring || solid) || (ring && bar)
        });
        let params = |ring_points| ContourParams {
            min_outer_perimeter: 12,
            max_outer_perimeter: 100,
            min_loose_hole_perimeter: 50,
            ring_points,
        };
        let mut c = Contours::boxed(120, 80, 10_000, 100).unwrap();
        c.run(&b, &params(4096));
        let holes: Vec<Border> = c.borders().iter().filter(|b| b.is_hole).copied().collect();
        assert_eq!(holes.len(), 2, "{:?}", c.borders());
        let (ring, solid) = if holes[0].bbox[0] < 60 {
            (holes[0], holes[1])
        } else {
            (holes[1], holes[0])
        };
        // The solid square keeps no points; the ring all of them, in one closed chain.
        assert_eq!(solid.len, 0);
        assert_eq!(ring.len, ring.perimeter);
        let pts = c.points(&ring);
        // Every point is ink beside the ring's paper; the chain takes in the square's
        // outline (rows and columns 26 and 53) and the table's edge around the ring (19, 60).
        let paper = |x: i32, y: i32| !b.get(x as isize, y as isize);
        for &[x, y] in pts {
            let (x, y) = (x as i32, y as i32);
            assert!(!paper(x, y), "({x}, {y}) is paper");
            let beside = (-1..=1).any(|dy| (-1..=1).any(|dx| paper(x + dx, y + dy)));
            assert!(beside, "({x}, {y}) is not beside the ring");
        }
        for p in [
            [40, 26],
            [26, 40],
            [53, 30],
            [30, 53],
            [40, 19],
            [19, 40],
            [60, 30],
        ] {
            assert!(pts.contains(&p), "{p:?} missing");
        }
        for (a, b) in pts.iter().zip(pts.iter().cycle().skip(1)) {
            let d = (a[0] as i32 - b[0] as i32)
                .abs()
                .max((a[1] as i32 - b[1] as i32).abs());
            assert!(d <= 1, "{a:?} -> {b:?}");
        }
        // Its area and box as a hole without points has them.
        let mut d = Contours::boxed(120, 80, 10_000, 100).unwrap();
        d.run(&b, &params(0));
        let same = d
            .borders()
            .iter()
            .find(|h| h.is_hole && h.bbox == ring.bbox)
            .unwrap();
        assert_eq!(same.len, 0);
        assert_eq!(
            (same.area, same.centroid, same.perimeter),
            (ring.area, ring.centroid, ring.perimeter)
        );
        // A share too small for the ring keeps none of it.
        d.run(&b, &params(100));
        assert!(d.borders().iter().all(|h| h.len == 0 || !h.is_hole));
    }

    #[test]
    fn a_probe_from_any_pixel_of_a_border_gives_its_box_and_area_with_the_sign_of_its_kind() {
        // The square with a hole of the test above, and a diagonal line beside it.
        let b = image(100, 60, |x, y| {
            let sq = (50..80).contains(&x) && (10..40).contains(&y);
            let hole = (60..70).contains(&x) && (20..30).contains(&y);
            (sq && !hole) || (x < 30 && x + 5 == y)
        });
        let mut c = Contours::boxed(100, 60, 10_000, 100).unwrap();
        c.run(&b, &ALL);
        let square = |hole: bool| {
            *c.borders()
                .iter()
                .find(|b| b.is_hole == hole && b.bbox[0] >= 50)
                .unwrap()
        };
        let (outer, hole) = (square(false), square(true));
        // The outer border from its west side (the left column) and from its north side (the
        // top row), at several pixels: the traced border's box, area and length every time.
        for (x, y, dir) in [
            (50, 10, 4),
            (50, 25, 4),
            (50, 39, 4),
            (65, 10, 2),
            (79, 10, 2),
        ] {
            let p = probe(&b, x, y, dir, 10_000, |_, _| ()).unwrap();
            assert_eq!(p.bbox, outer.bbox, "from ({x}, {y})");
            assert!(
                p.area2 < 0 && (-p.area2 as f32 * 0.5 - outer.area).abs() < 0.5,
                "{p:?}"
            );
            assert_eq!(p.steps, outer.perimeter);
        }
        // The hole from its west side (the ink right of it runs along it): positive.
        let p = probe(&b, 70, 25, 4, 10_000, |_, _| ()).unwrap();
        assert!(
            p.area2 > 0 && (p.area2 as f32 * 0.5 - hole.area).abs() < 0.5,
            "{p:?}"
        );
        assert_eq!(p.steps, hole.perimeter);
        // A line encloses nothing; a step limit below the length gives up; paper, or ink
        // without paper on the side asked, is no start.
        let line = probe(&b, 10, 15, 4, 10_000, |_, _| ()).unwrap();
        assert_eq!((line.area2, line.bbox), (0, [0, 5, 29, 34]));
        assert_eq!(probe(&b, 50, 25, 4, 100, |_, _| ()), None);
        assert_eq!(probe(&b, 45, 25, 4, 10_000, |_, _| ()), None);
        assert_eq!(probe(&b, 55, 25, 4, 10_000, |_, _| ()), None);
    }

    #[test]
    fn nested_squares_keep_the_hierarchy() {
        // Ink ring, paper inside, an ink island inside that, with its own hole.
        let b = image(80, 80, |x, y| {
            let d = (x as i32 - 40).abs().max((y as i32 - 40).abs());
            (30..=35).contains(&d) || (5..=15).contains(&d)
        });
        let mut c = Contours::boxed(80, 80, 10_000, 100).unwrap();
        c.run(&b, &ALL);
        let bs = c.borders();
        let outers: Vec<_> = bs.iter().filter(|b| !b.is_hole).collect();
        let holes: Vec<_> = bs.iter().filter(|b| b.is_hole).collect();
        assert_eq!((outers.len(), holes.len()), (2, 2), "{bs:?}");
        // The island's outer border sits in the ring's hole, which sits in the ring.
        let island = bs
            .iter()
            .position(|b| !b.is_hole && b.bbox[0] == 25)
            .unwrap();
        let ring_hole = bs[island].parent as usize;
        assert!(bs[ring_hole].is_hole);
        let ring = bs[ring_hole].parent as usize;
        assert_eq!(bs[ring].bbox, [5, 5, 75, 75]);
    }

    #[test]
    fn single_pixels_lines_and_diagonals_terminate() {
        let b = image(70, 20, |x, y| {
            (x == 3 && y == 3) || (y == 10 && (10..40).contains(&x)) || (x + 2 == y + 45 && x < 62)
        });
        let mut c = Contours::boxed(70, 20, 10_000, 100).unwrap();
        c.run(&b, &ALL);
        assert_eq!(c.borders().iter().filter(|b| !b.is_hole).count(), 3);
        assert!(!c.truncated());
    }

    #[test]
    fn neighbour_masks_match_pixel_by_pixel_reads_everywhere() {
        // Noise across word edges and frame edges, for widths on and off a word's length.
        for (w, h) in [
            (1, 1),
            (2, 3),
            (63, 5),
            (64, 4),
            (65, 6),
            (130, 7),
            (200, 3),
        ] {
            let mut state = 0x9e37_79b9_u32 ^ (w * 31 + h) as u32;
            let mut noise = |_x: usize, _y: usize| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                state >> 31 == 1
            };
            let mut b = BinaryImage::boxed(w, h).unwrap();
            for y in 0..h {
                for x in 0..w {
                    b.set(x, y, noise(x, y));
                }
            }
            for y in 0..h as i32 {
                for x in 0..w as i32 {
                    let want = (0..8).fold(0u8, |m, d| {
                        let ink = b.get((x + DX[d]) as isize, (y + DY[d]) as isize);
                        m | (u8::from(ink) << d)
                    });
                    assert_eq!(neighbours(&b, w, h, x, y), want, "{w}x{h} at ({x}, {y})");
                }
            }
        }
    }

    #[test]
    fn arena_limit_is_reported_not_a_panic() {
        let b = image(64, 64, |x, y| (x / 8 + y / 8) % 2 == 0);
        let mut c = Contours::boxed(64, 64, 50, 4).unwrap();
        c.run(&b, &ALL);
        assert!(c.truncated());
        assert!(c.borders().len() <= 4);
    }
}
