//! Empty-space skipping: a coarse grid of blocks over the band's bounding box, a block
//! occupied when a band cell lies within one cube side of it. A ray crosses the empty
//! blocks in front of the surface one block per step (a cell walk over the blocks), and the
//! lattice tracer starts at the first occupied block: no surface can be met before it.
//! Gaps between occupied blocks are traced through: restarting the tracer after each gap
//! costs more than the few lattice steps it would save.

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;

use crate::geometry::at;

use super::band::SurfaceBand;

/// Side of a block, in cube sides: 2 leaves a thinner occupied shell to trace through than
/// 4, while blocks of 1 would make the block walk itself the larger cost.
const BLOCK_CUBES: i64 = 2;

/// Side of a group of boundary blocks (see `boundary_cells`), in blocks.
const GROUP_BLOCKS: usize = 2;

#[derive(Debug, Clone)]
pub struct Occupancy {
    /// Lowest corner of the grid, lattice units.
    lo: [f64; 3],
    /// Block side, lattice units.
    block: f64,
    dims: [usize; 3],
    occupied: Vec<bool>,
    /// The boundary blocks (occupied, with an empty face neighbour or on the grid's
    /// side), as [ix, iy, iz].
    boundary: Vec<[usize; 3]>,
    /// The GROUP_BLOCKS³ groups of blocks that hold a boundary block, as [gx, gy, gz].
    boundary_groups: Vec<[usize; 3]>,
}

impl Occupancy {
    /// The grid over the band's bounding box, one unit wider each side, for a lattice of
    /// `stride` lattice units per cube side. Integer arithmetic: it marks blocks for every
    /// band cell, and integer block indices cost less than float ones. In parallel over
    /// the band cells, so it must not run inside a lock that another rayon task can wait
    /// on (a worker would steal that task and wait on the lock its own thread holds): the
    /// surface builds it with its band.
    pub fn new(band: &SurfaceBand, stride: i64) -> Self {
        let (lo, hi) = if band.is_empty() {
            ([0; 3], [1; 3])
        } else {
            let (lo, hi) = band.bounds();
            (lo.map(|c| c - 1), hi.map(|c| c + 1))
        };
        let block = BLOCK_CUBES * stride;
        let dims =
            [0, 1, 2].map(|a| (((hi[a] - lo[a]) as u64).div_ceil(block as u64)).max(1) as usize);
        let blocks = dims[0] * dims[1] * dims[2];
        let grid = band.grid();
        // Bricks are whole blocks (4 cube sides to 2), so every brick's corner lies at the
        // same place in its block: a brick's place marks the same blocks relative to the
        // block of the brick's corner, within −1 ..= 3 along each axis (a window of 5³).
        let corner = grid.brick_corner(0);
        let within = [0, 1, 2].map(|a| (corner[a] - lo[a]).rem_euclid(block));
        let place_blocks: Vec<u128> = grid
            .brick_offsets()
            .iter()
            .map(|d| {
                let near = |a: usize| {
                    [-stride, stride].map(|e| (within[a] + d[a] + e).div_euclid(block) + 1)
                };
                let (x, y, z) = (near(0), near(1), near(2));
                let mut bits = 0u128;
                for k in z {
                    for j in y {
                        for i in x {
                            bits |= 1 << ((k * 5 + j) * 5 + i);
                        }
                    }
                }
                bits
            })
            .collect();
        // One grid for all threads: a mark is a relaxed store of true, which every thread
        // may make to any block, and one grid touches far less fresh memory than a grid a
        // share of the bricks.
        let marks: Vec<AtomicBool> = (0..blocks).map(|_| AtomicBool::new(false)).collect();
        band.for_each_brick(|corner, cells| {
            let mut window = cells.fold(0u128, |w, local| w | place_blocks[local]);
            let base = [0, 1, 2].map(|a| (corner[a] - lo[a]).div_euclid(block) - 1);
            // Blocks off the grid are clamped onto its side, as each cell's would be.
            let at = |a: usize, o: i64| (base[a] + o).clamp(0, dims[a] as i64 - 1) as usize;
            while window != 0 {
                let bit = window.trailing_zeros() as i64;
                window &= window - 1;
                let (i, j, k) = (at(0, bit % 5), at(1, (bit / 5) % 5), at(2, bit / 25));
                marks[(k * dims[1] + j) * dims[0] + i].store(true, Ordering::Relaxed);
            }
        });
        let occupied: Vec<bool> = marks.into_iter().map(AtomicBool::into_inner).collect();
        let (lo, block) = (lo.map(|c| c as f64), block as f64);
        let boundary = boundary(dims, &occupied);
        let boundary_groups = groups(dims, &boundary);
        Occupancy {
            lo,
            block,
            dims,
            occupied,
            boundary,
            boundary_groups,
        }
    }

    /// The bounding box of the band, one lattice unit wider each side (lattice units).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        (
            self.lo,
            [0, 1, 2].map(|a| self.lo[a] + self.dims[a] as f64 * self.block),
        )
    }

    /// The boundary blocks (see `boundary`), or with `grouped` the GROUP_BLOCKS³ groups
    /// of blocks that hold one: every occupied block a ray from outside them meets is
    /// entered, and left for the last time, through such a block. For `cell_box`.
    pub fn boundary_cells(&self, grouped: bool) -> &[[usize; 3]] {
        if grouped {
            &self.boundary_groups
        } else {
            &self.boundary
        }
    }

    /// The box (lo, hi) of block, or with `grouped` of group, g: lattice units, cut to
    /// the grid.
    pub fn cell_box(&self, grouped: bool, g: [usize; 3]) -> ([f64; 3], [f64; 3]) {
        let side = if grouped { GROUP_BLOCKS } else { 1 };
        let lo = [0, 1, 2].map(|a| self.lo[a] + (g[a] * side) as f64 * self.block);
        let hi = [0, 1, 2].map(|a| {
            let end = ((g[a] + 1) * side).min(self.dims[a]);
            self.lo[a] + end as f64 * self.block
        });
        (lo, hi)
    }

    /// Where the ray o + t·d (lattice units, `inv` = 1/d per axis, shared with the caller's
    /// clip) enters the first occupied block within [t0, t1], and how many empty blocks it
    /// crosses before; None when every block it crosses is empty. [t0, t1] must lie within
    /// the ray's clip to `bounds()` (the caller has clipped it already, and clipping again
    /// would cost every traced ray a second slab test); a point rounding just outside
    /// falls in the nearest block.
    pub fn first_occupied(
        &self,
        o: [f64; 3],
        d: [f64; 3],
        inv: [f64; 3],
        t0: f64,
        t1: f64,
    ) -> Option<(f64, u64)> {
        let (ta, tb) = (t0, t1);
        if ta > tb {
            return None;
        }
        // Amanatides–Woo over the blocks.
        let x = at(o, d, ta);
        let mut idx = [0i64; 3];
        let mut step = [0i64; 3];
        let mut t_next = [f64::INFINITY; 3];
        let mut t_delta = [f64::INFINITY; 3];
        // The block side is a power of two: multiplying by its inverse is exact.
        let per_block = 1.0 / self.block;
        for a in 0..3 {
            // Truncation is the floor here: a point rounding below the grid (negative)
            // is clamped to block 0 either way.
            let c = (x[a] - self.lo[a]) * per_block;
            idx[a] = (c as i64).clamp(0, self.dims[a] as i64 - 1);
            // A zero or subnormal component has no finite inverse: no steps along it.
            if inv[a].is_finite() {
                step[a] = if d[a] > 0.0 { 1 } else { -1 };
                let edge = self.lo[a] + (idx[a] + (d[a] > 0.0) as i64) as f64 * self.block;
                t_next[a] = (edge - o[a]) * inv[a];
                t_delta[a] = self.block * inv[a].abs();
            }
        }
        // The entry into block idx, from its own faces rather than the walk's running sum:
        // the same value wherever the walk started (see `first_hit_in_span`).
        let entry = |idx: [i64; 3]| {
            let mut t = ta;
            for a in 0..3 {
                if step[a] != 0 {
                    let face = self.lo[a] + (idx[a] + (step[a] < 0) as i64) as f64 * self.block;
                    t = t.max((face - o[a]) * inv[a]);
                }
            }
            t
        };
        // At most one step per block along each axis.
        let bound = self.dims.iter().sum::<usize>() as u64 + 3;
        for empty in 0..bound {
            let k =
                (idx[2] as usize * self.dims[1] + idx[1] as usize) * self.dims[0] + idx[0] as usize;
            if self.occupied[k] {
                return Some((entry(idx), empty));
            }
            let axis = if t_next[0] <= t_next[1] && t_next[0] <= t_next[2] {
                0
            } else if t_next[1] <= t_next[2] {
                1
            } else {
                2
            };
            let t = t_next[axis];
            idx[axis] += step[axis];
            if t >= tb || idx[axis] < 0 || idx[axis] >= self.dims[axis] as i64 {
                return None;
            }
            t_next[axis] += t_delta[axis];
        }
        None
    }
}

/// Index k of a grid of `dims` cells (x fastest) as [ix, iy, iz].
fn grid_coords(dims: [usize; 3], k: usize) -> [usize; 3] {
    [
        k % dims[0],
        (k / dims[0]) % dims[1],
        k / (dims[0] * dims[1]),
    ]
}

/// The groups (see `GROUP_BLOCKS`) that hold one of the given blocks, in index order.
fn groups(dims: [usize; 3], blocks: &[[usize; 3]]) -> Vec<[usize; 3]> {
    let g = dims.map(|n| n.div_ceil(GROUP_BLOCKS));
    let mut marked = vec![false; g[0] * g[1] * g[2]];
    for b in blocks {
        let gi = b.map(|i| i / GROUP_BLOCKS);
        marked[(gi[2] * g[1] + gi[1]) * g[0] + gi[0]] = true;
    }
    (0..marked.len())
        .filter(|&k| marked[k])
        .map(|k| grid_coords(g, k))
        .collect()
}

/// The occupied blocks ([ix, iy, iz], in index order) that have an empty face neighbour or
/// lie on the grid's side. A ray from outside the occupied blocks enters them, and leaves
/// them for the last time, through such a block: the block walk moves face to face, so
/// the block before the first occupied one is an empty face neighbour or outside the grid.
fn boundary(dims: [usize; 3], occupied: &[bool]) -> Vec<[usize; 3]> {
    let [nx, ny, nz] = dims;
    let at = |i: usize, j: usize, k: usize| occupied[(k * ny + j) * nx + i];
    // Slice by slice in parallel, collected in slice order.
    (0..nz)
        .into_par_iter()
        .flat_map_iter(|k| {
            (0..ny).flat_map(move |j| {
                (0..nx).filter_map(move |i| {
                    let side =
                        i == 0 || j == 0 || k == 0 || i + 1 == nx || j + 1 == ny || k + 1 == nz;
                    let open = at(i, j, k)
                        && (side
                            || !at(i - 1, j, k)
                            || !at(i + 1, j, k)
                            || !at(i, j - 1, k)
                            || !at(i, j + 1, k)
                            || !at(i, j, k - 1)
                            || !at(i, j, k + 1));
                    open.then_some([i, j, k])
                })
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::LatticeKind;
    use crate::surface::band::pack;

    #[test]
    fn a_block_is_occupied_exactly_when_a_band_cell_lies_within_a_cube_side() {
        for kind in LatticeKind::ALL {
            let s = kind.coset_stride();
            let mut state = 11u64;
            let mut next = |n: i64| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (state >> 33) as i64 % n
            };
            // Runs and gaps along x, so that runs within a brick's row are merged and
            // places apart are not.
            let points: Vec<[i64; 3]> = (0..300)
                .map(|_| [next(40), next(12), next(12)].map(|c| s * c))
                .filter(|p| kind.contains(*p))
                .collect();
            let keys: Vec<_> = points.iter().map(|&p| pack(p)).collect();
            let band = SurfaceBand::from_points(kind, &keys);
            let occupancy = Occupancy::new(&band, s);
            let block = occupancy.block as i64;
            let lo = occupancy.lo.map(|c| c as i64);
            let dims = occupancy.dims;
            let cell =
                |x: i64, a: usize| ((x - lo[a]).div_euclid(block)).clamp(0, dims[a] as i64 - 1);
            for k in 0..dims[2] as i64 {
                for j in 0..dims[1] as i64 {
                    for i in 0..dims[0] as i64 {
                        let near = points.iter().any(|p| {
                            [i, j, k]
                                .iter()
                                .enumerate()
                                .all(|(a, &b)| (cell(p[a] - s, a)..=cell(p[a] + s, a)).contains(&b))
                        });
                        let at = ((k as usize * dims[1] + j as usize) * dims[0]) + i as usize;
                        assert_eq!(occupancy.occupied[at], near, "{kind:?} block {i} {j} {k}");
                    }
                }
            }
        }
    }
}
