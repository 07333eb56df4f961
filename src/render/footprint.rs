//! The screen footprint of the occupied blocks, for the camera's own rays. Every occupied
//! block a camera ray passes through is entered through a boundary block of the occupancy
//! grid (`Occupancy::boundary_cells`), so projecting those blocks into the image gives, per
//! bin of BIN×BIN pixels, the interval of ray parameter outside which no camera ray through
//! the bin meets an occupied block. A ray whose bin no block covers is background without
//! being traced; the others are traced only over their bin's interval. Built once a frame,
//! because many rays miss the box or would cross dozens of empty blocks one at a time.

use rayon::prelude::*;

use crate::surface::Surface;

use super::camera::Camera;

/// Side of a bin, pixels. A block of 2 cube sides covers a few pixels in the paper's view,
/// so a 4-pixel bin keeps the intervals within a block or two of each ray's own.
const BIN: u32 = 4;

/// Camera rays per boundary block below which the footprint projects groups of blocks
/// (`Occupancy::boundary_cells`): a group's box costs one projection instead of up to
/// eight, but its bounds are a block looser, so each ray crosses more empty blocks and
/// traces further. Grouping pays where few rays share a block and costs where many do;
/// 16 lies between the two.
const GROUP_BELOW_RAYS_PER_BLOCK: usize = 16;

/// How far past the last block a ray is still traced, cube sides: the paper's line visits
/// cells up to 0.83 a off the ray, and a band cell lies a cube side inside its blocks.
const FAR_MARGIN_CUBES: f64 = 3.0;

/// Per bin, the ray-parameter interval in which camera rays through it can meet occupied
/// blocks (world units along the unit ray direction).
#[derive(Debug, Clone)]
pub struct BlockFootprint {
    /// Whether groups of blocks were projected (`GROUP_BELOW_RAYS_PER_BLOCK`).
    grouped: bool,
    /// Per bin, near: a lower bound of the entry, +∞ where no block covers the bin; far:
    /// an upper bound of the exit, with the tracer's margin.
    bins: Bins,
}

/// x as f32, rounded down (`up` false) or up.
fn to_f32(x: f64, up: bool) -> f32 {
    let y = x as f32;
    match (up, f64::from(y).partial_cmp(&x)) {
        (false, Some(std::cmp::Ordering::Greater)) => y.next_down(),
        (true, Some(std::cmp::Ordering::Less)) => y.next_up(),
        _ => y,
    }
}

/// The bins of a frame: columns, rows and per bin the interval (`BlockFootprint`).
#[derive(Debug, Clone)]
struct Bins {
    cols: usize,
    rows: usize,
    near: Vec<f32>,
    far: Vec<f32>,
}

impl Bins {
    fn new(cols: usize, rows: usize) -> Self {
        Bins {
            cols,
            rows,
            near: vec![f32::INFINITY; cols * rows],
            far: vec![f32::NEG_INFINITY; cols * rows],
        }
    }

    /// Widens the bins under image rectangle x × y to hold [t0, t1].
    fn cover(&mut self, x: (f64, f64), y: (f64, f64), (t0, t1): (f32, f32)) {
        let range = |(v0, v1): (f64, f64), n: usize| {
            let b0 = (v0 / BIN as f64).floor().max(0.0);
            let b1 = (v1 / BIN as f64).floor().min(n as f64 - 1.0);
            (b0 <= b1).then_some((b0 as usize, b1 as usize))
        };
        let (Some((c0, c1)), Some((r0, r1))) = (range(x, self.cols), range(y, self.rows)) else {
            return;
        };
        for r in r0..=r1 {
            let row = r * self.cols;
            for k in row + c0..=row + c1 {
                self.near[k] = self.near[k].min(t0);
                self.far[k] = self.far[k].max(t1);
            }
        }
    }

    fn merge(mut self, o: Bins) -> Bins {
        for (a, b) in self.near.iter_mut().zip(&o.near) {
            *a = a.min(*b);
        }
        for (a, b) in self.far.iter_mut().zip(&o.far) {
            *a = a.max(*b);
        }
        self
    }
}

impl BlockFootprint {
    /// The footprint of `surface`'s occupied blocks seen by `camera`, which casts
    /// `rays_per_pixel` camera rays a pixel; None when a block is not wholly in front of a
    /// perspective eye (it has no bounded image): rays are then traced over the whole box.
    pub fn new(surface: &Surface, camera: &Camera, rays_per_pixel: usize) -> Option<Self> {
        let lattice = surface.lattice();
        let (w, h) = (camera.width() as usize, camera.height() as usize);
        let bin = BIN as usize;
        let (cols, rows) = (w.div_ceil(bin), h.div_ceil(bin));
        let margin = FAR_MARGIN_CUBES * lattice.spacing();
        let occupancy = surface.occupancy();
        let rays = rays_per_pixel * w * h;
        let grouped = rays < GROUP_BELOW_RAYS_PER_BLOCK * occupancy.boundary_cells(false).len();
        let blocks = occupancy.boundary_cells(grouped);
        // One map per thread, merged: min and max do not depend on the order.
        let chunk = blocks.len().div_ceil(rayon::current_num_threads()).max(1);
        let bins = blocks
            .par_chunks(chunk)
            .map(|chunk| {
                let mut bins = Bins::new(cols, rows);
                for &b in chunk {
                    let (lo, hi) = occupancy.cell_box(grouped, b);
                    let img = camera.project_box(lattice.to_world(lo), lattice.to_world(hi))?;
                    // Widened by rounding's worth so that no ray that meets the block is
                    // left out.
                    let slack = 1e-6 * (1.0 + img.x.0.abs().max(img.x.1.abs()));
                    let slack_y = 1e-6 * (1.0 + img.y.0.abs().max(img.y.1.abs()));
                    let (t0, t1) = img.t;
                    bins.cover(
                        (img.x.0 - slack, img.x.1 + slack),
                        (img.y.0 - slack_y, img.y.1 + slack_y),
                        (
                            to_f32(t0 - 1e-9 * t0.abs() - 1e-6 * margin, false),
                            to_f32(t1 + 1e-9 * t1.abs() + margin, true),
                        ),
                    );
                }
                Some(bins)
            })
            .collect::<Option<Vec<Bins>>>()?
            .into_iter()
            .reduce(Bins::merge)
            .unwrap_or_else(|| Bins::new(cols, rows));
        Some(BlockFootprint { grouped, bins })
    }

    /// Whether it projected groups of blocks rather than blocks.
    pub fn grouped(&self) -> bool {
        self.grouped
    }

    /// The ray-parameter interval of the camera ray through image point (x, y) in which
    /// it can meet an occupied block; None when it meets none.
    #[inline]
    pub fn span(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let b = &self.bins;
        let per_px = 1.0 / BIN as f64;
        let c = ((x * per_px) as usize).min(b.cols - 1);
        let r = ((y * per_px) as usize).min(b.rows - 1);
        let k = r * b.cols + c;
        let near = b.near[k];
        near.is_finite()
            .then(|| (f64::from(near), f64::from(b.far[k])))
    }
}
