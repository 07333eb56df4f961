//! A cubic input's samples on a lattice, thresholded at an iso-value without resampling
//! the whole volume: the spline's block ranges say which blocks lie wholly on one side
//! of iso, and only the lattice points in the other blocks are evaluated (as
//! `resample` evaluates them, so the flags are those of the resampled samples).

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use crate::lattice::{set_bit, set_bits, LatticeBits};

use super::bspline::{
    evaluate_product_box, BSpline, BlockRanges, BlockSide, BoxScratch, ProductGrid,
};
use super::placement::Placement;
use super::{Cancel, Cancelled, VolumeError};

/// The lattice samples' sides of an iso-value: set where the resampled value is ≥ iso.
#[derive(Debug, Clone, PartialEq)]
pub struct Thresholded {
    pub sides: LatticeBits,
    pub counts: ThresholdCounts,
}

/// How much of the lattice a thresholding evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ThresholdCounts {
    /// Lattice points whose value was evaluated (the others lie in one-sided blocks).
    pub evaluated: usize,
    /// Blocks of the spline, and those whose range straddles iso.
    pub blocks: usize,
    pub straddling: usize,
}

/// The runs of consecutive indices whose taps fall in the same block along axis `a`.
fn block_runs(ranges: &BlockRanges, grid: &ProductGrid, a: usize) -> Vec<(usize, Range<usize>)> {
    let mut runs: Vec<(usize, Range<usize>)> = Vec::new();
    for (i, tap) in grid.taps(a).iter().enumerate() {
        let b = ranges.block_of(a, tap);
        match runs.last_mut() {
            Some((last, r)) if *last == b => r.end = i + 1,
            _ => runs.push((b, i..i + 1)),
        }
    }
    runs
}

/// Calls `f` with each maximal span of indices whose consecutive block `runs` lie on one
/// side, so neighbouring straddling blocks are evaluated as one box (one Y and Z pass
/// over longer rows; the values are the same).
fn for_same_side_spans(
    runs: &[(usize, Range<usize>)],
    side_of: impl Fn(usize) -> BlockSide,
    mut f: impl FnMut(BlockSide, Range<usize>),
) {
    let mut rest = runs;
    while let Some((first, _)) = rest.first() {
        let side = side_of(*first);
        let n = rest
            .iter()
            .position(|(b, _)| side_of(*b) != side)
            .unwrap_or(rest.len());
        let span = rest[0].1.start..rest[n - 1].1.end;
        f(side, span);
        rest = &rest[n..];
    }
}

/// The sides of every point of `placement` at `iso`, from `spline` (the input's
/// interpolating spline): set where its value is ≥ iso. `cancel` is asked once per
/// z-run of blocks of every coset.
pub fn threshold_on_lattice(
    spline: &BSpline,
    placement: &Placement,
    iso: f64,
    cancel: Cancel<'_>,
) -> Result<Thresholded, VolumeError> {
    let ranges = BlockRanges::of(spline);
    let blocks = ranges.blocks();
    let straddling = (0..blocks[2])
        .flat_map(|z| (0..blocks[1]).flat_map(move |y| (0..blocks[0]).map(move |x| [x, y, z])))
        .filter(|&b| ranges.side(b, iso) == BlockSide::Straddles)
        .count();
    let layout = &placement.layout;
    let h = placement.lattice.unit_length();
    let step = layout.kind().coset_stride() as f64 * h;
    let origin = placement.lattice.origin();
    let mut sides = LatticeBits::zeros(layout.clone());
    let evaluated = AtomicUsize::new(0);
    let cosets: Vec<_> = layout
        .cosets()
        .iter()
        .map(|c| {
            let start = [0, 1, 2].map(|a| origin[a] + c.first[a] as f64 * h);
            let grid = ProductGrid::new(spline, start, [step; 3], c.dims);
            let runs = [0, 1, 2].map(|a| block_runs(&ranges, &grid, a));
            (grid, runs, c.dims)
        })
        .collect();
    // One work item per z-run of blocks of a coset: a contiguous part of its storage.
    let shapes: Vec<_> = (0..cosets.len()).map(|c| sides.rows(c)).collect();
    let mut rest = sides.words_mut();
    let mut work = Vec::new();
    for (coset, shape) in cosets.iter().zip(&shapes) {
        let (_, runs, _) = coset;
        let slice = shape.slice_words();
        // The margin slice before the coset's first.
        rest = &mut rest[slice..];
        for (bz, kz) in &runs[2] {
            let (chunk, after) = rest.split_at_mut(kz.len() * slice);
            rest = after;
            work.push((*bz, kz.clone(), chunk, coset, shape));
        }
        rest = &mut rest[slice..];
    }
    work.into_par_iter().try_for_each_init(
        || (BoxScratch::default(), Vec::new()),
        |(scratch, values), (bz, kz, chunk, (grid, runs, _), shape)| {
            cancel.check()?;
            for (by, jy) in &runs[1] {
                let side_of = |bx| ranges.side([bx, *by, bz], iso);
                for_same_side_spans(&runs[0], side_of, |side, ix| {
                    if side == BlockSide::Below {
                        return;
                    }
                    if side == BlockSide::Straddles {
                        let range = [ix.clone(), jy.clone(), kz.clone()];
                        evaluate_product_box(spline, grid, range, values, scratch);
                        evaluated.fetch_add(values.len(), Ordering::Relaxed);
                    }
                    let mut v = values.iter();
                    for k in 0..kz.len() {
                        for j in jy.clone() {
                            let start = (k * shape.slice_rows + j + 1) * shape.row_words;
                            let row = &mut chunk[start..][..shape.row_words];
                            match side {
                                BlockSide::Above => set_bits(row, ix.clone()),
                                // Below spans returned above: their bits stay clear.
                                BlockSide::Below => {}
                                BlockSide::Straddles => {
                                    for (i, x) in ix.clone().zip(&mut v) {
                                        if f64::from(*x) >= iso {
                                            set_bit(row, i);
                                        }
                                    }
                                }
                            }
                        }
                    }
                });
            }
            Ok::<(), Cancelled>(())
        },
    )?;
    Ok(Thresholded {
        sides,
        counts: ThresholdCounts {
            evaluated: evaluated.into_inner(),
            blocks: blocks.iter().product(),
            straddling,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::LatticeKind;
    use crate::volume::resample::{resample, resampling_placement};
    use crate::volume::CubicVolume;

    fn ball(n: usize, radius: f64) -> CubicVolume {
        let c = (n - 1) as f64 / 2.0;
        let data = (0..n * n * n)
            .map(|i| {
                let p = [i % n, (i / n) % n, i / (n * n)].map(|x| x as f64 - c);
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                (1.0 - (r - radius).tanh()) as f32 * 0.5
            })
            .collect();
        CubicVolume::new([n, n, n], [1.0; 3], data)
    }

    #[test]
    fn the_flags_are_those_of_the_resampled_values() {
        let v = ball(40, 11.0);
        let spline = BSpline::interpolate(&v).unwrap();
        for (kind, density) in [
            (LatticeKind::Bcc, 1.0),
            (LatticeKind::Fcc, 1.3),
            (LatticeKind::Cc, 2.0),
        ] {
            let dense = resample(&v, kind, density, false).unwrap().volume;
            let placement = resampling_placement(&v, kind, density).unwrap();
            for iso in [0.5, 0.93, 1e-4] {
                let t = threshold_on_lattice(&spline, &placement, iso, Cancel::NEVER).unwrap();
                let data = dense.grid.data();
                let want = LatticeBits::from_index_fn(dense.grid.layout().clone(), |i| {
                    f64::from(data[i]) >= iso
                });
                assert_eq!(t.sides, want, "{kind} {density} iso {iso}");
                assert!(t.counts.straddling < t.counts.blocks, "{kind} iso {iso}");
                assert!(t.counts.evaluated < dense.grid.layout().len());
            }
        }
    }

    #[test]
    fn a_cancelled_check_stops_the_thresholding() {
        let v = ball(24, 7.0);
        let spline = BSpline::interpolate(&v).unwrap();
        let placement = resampling_placement(&v, LatticeKind::Bcc, 1.0).unwrap();
        let never = || false;
        let err = threshold_on_lattice(&spline, &placement, 0.5, Cancel::new(&never)).unwrap_err();
        assert!(matches!(err, VolumeError::Cancelled(_)), "{err}");
    }
}
