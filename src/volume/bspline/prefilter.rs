//! The exact interpolating prefilter of the cubic B-spline (Unser, Aldroubi, Eden 1991;
//! Thévenaz, Blu, Unser 2000): per line, gain 6 then one causal and one anticausal
//! first-order recursion with pole z = √3 − 2, under mirror-symmetric boundary conditions.
//! The causal initial value is the exact sum over one period of the mirrored line (no
//! truncated horizon), the anticausal one the exact "in-place" closed form.
//!
//! The recursions run in f32 (filter coefficients computed in f64): the spline still
//! reproduces its samples far inside the 1e-5 of the range asked for, and f32 halves the
//! scratch and doubles the SIMD width.

use rayon::prelude::*;

use crate::volume::{all_finite, Cancel, Cancelled};

/// z = √3 − 2, the pole of the cubic B-spline's inverse filter 6 / (z⁻¹ + 4 + z).
pub const POLE: f64 = -0.267_949_192_431_122_7;
/// (1 − z)(1 − 1/z) = 6: the gain that makes the filter's DC response 1.
const GAIN: f32 = 6.0;

/// Lines of a filter pass: `len()` lines of equal lane count, filtered along the line
/// index, each lane on its own (so any grouping of lanes gives the same bits).
trait Lines {
    fn len(&self) -> usize;
    fn line(&self, k: usize) -> &[f32];
    fn line_mut(&mut self, k: usize) -> &mut [f32];
    /// Lines k and k + 1.
    fn pair_mut(&mut self, k: usize) -> (&mut [f32], &mut [f32]);
}

/// Lines stored one after the other in one buffer, `w` lanes each.
struct Contiguous<'a> {
    buf: &'a mut [f32],
    w: usize,
}

impl Lines for Contiguous<'_> {
    fn len(&self) -> usize {
        self.buf.len() / self.w
    }
    fn line(&self, k: usize) -> &[f32] {
        &self.buf[k * self.w..(k + 1) * self.w]
    }
    fn line_mut(&mut self, k: usize) -> &mut [f32] {
        &mut self.buf[k * self.w..(k + 1) * self.w]
    }
    fn pair_mut(&mut self, k: usize) -> (&mut [f32], &mut [f32]) {
        let (a, b) = self.buf[k * self.w..(k + 2) * self.w].split_at_mut(self.w);
        (a, b)
    }
}

/// Lanes `lanes` of rows held apart (one run of rows of each z-slab, for the z pass).
struct Strided<'r, 'a> {
    rows: &'r mut [&'a mut [f32]],
    lanes: std::ops::Range<usize>,
}

impl Lines for Strided<'_, '_> {
    fn len(&self) -> usize {
        self.rows.len()
    }
    fn line(&self, k: usize) -> &[f32] {
        &self.rows[k][self.lanes.clone()]
    }
    fn line_mut(&mut self, k: usize) -> &mut [f32] {
        &mut self.rows[k][self.lanes.clone()]
    }
    fn pair_mut(&mut self, k: usize) -> (&mut [f32], &mut [f32]) {
        let (a, b) = self.rows[k..k + 2].split_at_mut(1);
        (&mut a[0][self.lanes.clone()], &mut b[0][self.lanes.clone()])
    }
}

/// Filters the samples in `lines` into coefficients along the line index, in place, the
/// gain applied as each sample is first read (the same f32 products as scaling the line
/// first); `acc` is lane-wide scratch.
fn filter_lines<L: Lines>(lines: &mut L, acc: &mut Vec<f32>) {
    let m = lines.len();
    // A one-sample line is a constant: its coefficient is the sample.
    if m < 2 {
        return;
    }
    // Causal initial value c⁺[0] = Σ_{k=0}^{2m−3} z^k s̃[k] / (1 − z^{2m−2}) with s̃ the
    // mirrored line: s[0] + Σ_{k=1}^{m−2} (z^k + z^{2m−2−k}) s[k] + z^{m−1} s[m−1].
    let z_last = POLE.powi(m as i32 - 1);
    acc.clear();
    acc.extend(lines.line(0).iter().map(|&s| GAIN * s));
    // A weight that is 0 in f32 (z^k underflows past k ≈ 80) adds ±0 to every lane: the
    // line is not read for it, so a long line costs about 80 reads here, not m.
    let c = z_last as f32;
    if c != 0.0 {
        acc.iter_mut()
            .zip(lines.line(m - 1))
            .for_each(|(a, &s)| *a += c * (GAIN * s));
    }
    let mut zk = POLE;
    let mut z_mirror = z_last * z_last / POLE;
    for k in 1..m - 1 {
        let c = (zk + z_mirror) as f32;
        if c != 0.0 {
            acc.iter_mut()
                .zip(lines.line(k))
                .for_each(|(a, &s)| *a += c * (GAIN * s));
        }
        zk *= POLE;
        z_mirror /= POLE;
    }
    let norm = (1.0 / (1.0 - z_last * z_last)) as f32;
    let z = POLE as f32;
    lines
        .line_mut(0)
        .iter_mut()
        .zip(acc.iter())
        .for_each(|(c, a)| *c = a * norm);
    for k in 1..m {
        let (prev, cur) = lines.pair_mut(k - 1);
        cur.iter_mut()
            .zip(prev.iter())
            .for_each(|(c, p)| *c = GAIN * *c + z * p);
    }
    // Anticausal initial value c⁻[m−1] = z/(z²−1) · (c⁺[m−1] + z·c⁺[m−2]).
    let q = (POLE / (POLE * POLE - 1.0)) as f32;
    {
        let (before, last) = lines.pair_mut(m - 2);
        last.iter_mut()
            .zip(before.iter())
            .for_each(|(c, b)| *c = q * (*c + z * b));
    }
    for k in (0..m - 1).rev() {
        let (cur, next) = lines.pair_mut(k);
        cur.iter_mut()
            .zip(next.iter())
            .for_each(|(c, n)| *c = z * (n - *c));
    }
}

/// Rows of a slab transposed together for the x pass: their samples become the lanes of
/// one vectorised recursion, in a scratch block that stays in cache (32 KB for rows of
/// 256).
const X_ROWS: usize = 32;

/// Side of the square tiles `transpose` moves at once.
const TILE: usize = 4;

/// Writes the transpose of `src` (`h` rows of `w`) into `dst` (`w` rows of `h`): four
/// rows at a time, read as tiles of four columns, so the inner loop needs no index checks
/// on its reads (a strided iterator per row costs several instructions a sample).
fn transpose(src: &[f32], w: usize, dst: &mut [f32], h: usize) {
    let (h4, w4) = (h - h % TILE, w - w % TILE);
    for (jt, band) in src[..h4 * w].chunks_exact(TILE * w).enumerate() {
        let (r0, rest) = band.split_at(w);
        let (r1, rest) = rest.split_at(w);
        let (r2, r3) = rest.split_at(w);
        let tiles = r0[..w4]
            .chunks_exact(TILE)
            .zip(r1[..w4].chunks_exact(TILE))
            .zip(r2[..w4].chunks_exact(TILE))
            .zip(r3[..w4].chunks_exact(TILE));
        for (it, (((a, b), c), d)) in tiles.enumerate() {
            let columns: [[f32; TILE]; TILE] = std::array::from_fn(|p| [a[p], b[p], c[p], d[p]]);
            let at = it * TILE * h + jt * TILE;
            let out = &mut dst[at..at + (TILE - 1) * h + TILE];
            for (p, column) in columns.iter().enumerate() {
                out[p * h..p * h + TILE].copy_from_slice(column);
            }
        }
    }
    // The columns past the last whole tile, then the rows past the last band of four.
    for j in 0..h {
        let first = if j < h4 { w4 } else { 0 };
        for i in first..w {
            dst[i * h + j] = src[j * w + i];
        }
    }
}

/// Per-thread scratch of the x and y passes.
#[derive(Default)]
struct Scratch {
    block: Vec<f32>,
    acc: Vec<f32>,
}

/// Filters one z-slab (ny rows of nx) along x, then along y while it is in cache.
fn filter_slab_xy(slab: &mut [f32], nx: usize, s: &mut Scratch) {
    if nx > 1 {
        for rows in slab.chunks_mut(X_ROWS * nx) {
            let r = rows.len() / nx;
            // The transpose writes every element: only the length is set here.
            s.block.resize(nx * r, 0.0);
            transpose(rows, nx, &mut s.block, r);
            filter_lines(
                &mut Contiguous {
                    buf: &mut s.block,
                    w: r,
                },
                &mut s.acc,
            );
            transpose(&s.block, r, rows, nx);
        }
    }
    // The slab's rows are the lines of the y pass, x its lanes.
    filter_lines(&mut Contiguous { buf: slab, w: nx }, &mut s.acc);
}

/// Samples of one z-slab the z pass filters together, at least: whole consecutive rows
/// making a contiguous run of 8 KB in every slab, which the hardware prefetcher streams
/// (runs of one 1 KB row, small enough for the three sweeps to stay in the second-level
/// cache, take about 1.5 times as long at 256³).
const Z_RUN: usize = 2048;

/// Lanes of the z pass filtered at once, at most (16 KB of each slab): wider runs are
/// filtered in blocks, which bounds the lane-wide accumulator and the lines of a block.
const Z_LANES: usize = 4096;

/// The run of each z-slab the z pass filters together: whole rows, `Z_RUN` samples at
/// least, the slab at most.
fn z_run(nx: usize, ny: usize) -> usize {
    Z_RUN.div_ceil(nx).min(ny) * nx
}

/// Why the prefilter stopped.
#[derive(Debug, PartialEq)]
pub(super) enum Refused {
    Cancelled(Cancelled),
    /// The linear index of the first sample that is NaN or infinite (one would spread
    /// along every line through it).
    NonFinite(usize),
}

impl From<Cancelled> for Refused {
    fn from(c: Cancelled) -> Self {
        Refused::Cancelled(c)
    }
}

/// Turns samples (x fastest, dims all ≥ 1, len = nx·ny·nz) into interpolating cubic
/// B-spline coefficients in place: x and y slab by slab (each slab checked for finite
/// samples as it is first read), then z run of rows by run of rows, each pass parallel,
/// asking `cancel` before each of the two passes (a pass over a large volume is a
/// fraction of a second). A refused prefilter leaves `data` partly filtered, the slab of
/// the first non-finite sample not.
pub(super) fn prefilter(
    data: &mut [f32],
    dims: [usize; 3],
    cancel: Cancel<'_>,
) -> Result<(), Refused> {
    let [nx, ny, nz] = dims;
    cancel.check()?;
    let plane = nx * ny;
    let first_bad_slab = data
        .par_chunks_mut(plane)
        .enumerate()
        .map_init(Scratch::default, |s, (k, slab)| {
            let finite = all_finite(slab);
            if finite {
                filter_slab_xy(slab, nx, s);
            }
            (!finite).then_some(k)
        })
        .flatten()
        .min();
    if let Some(k) = first_bad_slab {
        let slab = &data[k * plane..(k + 1) * plane];
        let at = slab.iter().position(|v| !v.is_finite()).unwrap_or(0);
        return Err(Refused::NonFinite(k * plane + at));
    }
    cancel.check()?;
    if nz > 1 {
        // Run g of slab k goes to slot g·nz + k (all k of one run together), one
        // allocation; the runs of one g have the same length.
        let run = z_run(nx, ny);
        let runs = plane.div_ceil(run);
        let mut slots: Vec<Option<&mut [f32]>> = (0..runs * nz).map(|_| None).collect();
        for (k, slab) in data.chunks_mut(plane).enumerate() {
            for (g, piece) in slab.chunks_mut(run).enumerate() {
                slots[g * nz + k] = Some(piece);
            }
        }
        let mut pieces: Vec<&mut [f32]> = slots.into_iter().flatten().collect();
        pieces
            .par_chunks_mut(nz)
            .for_each_init(Vec::new, |acc, group| {
                let width = group[0].len();
                let mut lo = 0;
                while lo < width {
                    let hi = (lo + Z_LANES).min(width);
                    filter_lines(
                        &mut Strided {
                            rows: &mut *group,
                            lanes: lo..hi,
                        },
                        acc,
                    );
                    lo = hi;
                }
            });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::kernel::weights;
    use super::*;

    /// Value of the 1-D spline with coefficients c at integer i (t = 0, mirror ends).
    fn at_sample(c: &[f32], i: usize) -> f64 {
        let n = c.len();
        let w = weights(0.0);
        (0..3)
            .map(|q| {
                let j = super::super::kernel::mirror(i as i64 - 1 + q as i64, n);
                w[q] * c[j] as f64
            })
            .sum()
    }

    /// The filter as three passes of copied lines, each line's arithmetic in the order
    /// `filter_lines` keeps: the coefficients must agree to the bit.
    mod copied_lines {
        use super::super::{GAIN, POLE};
        use crate::volume::{Cancel, Cancelled};
        use rayon::prelude::*;

        /// Per-thread scratch: m lines × w lanes, and one lane-wide accumulator.
        #[derive(Default)]
        struct Scratch {
            lines: Vec<f32>,
            acc: Vec<f32>,
        }

        /// Filters `m` lines of `w` lanes each (lane fastest) along the line index, in place.
        /// The lines must already carry the gain (`GAIN` × samples).
        fn filter_lanes(buf: &mut [f32], acc: &mut Vec<f32>, m: usize, w: usize) {
            // A one-sample line is a constant: its coefficient is the sample.
            if m < 2 {
                return;
            }
            // Causal initial value c⁺[0] = Σ_{k=0}^{2m−3} z^k s̃[k] / (1 − z^{2m−2}) with s̃ the
            // mirrored line: s[0] + Σ_{k=1}^{m−2} (z^k + z^{2m−2−k}) s[k] + z^{m−1} s[m−1].
            let z_last = POLE.powi(m as i32 - 1);
            acc.clear();
            acc.extend_from_slice(&buf[..w]);
            let tail = &buf[(m - 1) * w..m * w];
            let c = z_last as f32;
            acc.iter_mut().zip(tail).for_each(|(a, s)| *a += c * s);
            let mut zk = POLE;
            let mut z_mirror = z_last * z_last / POLE;
            for k in 1..m - 1 {
                let c = (zk + z_mirror) as f32;
                acc.iter_mut()
                    .zip(&buf[k * w..(k + 1) * w])
                    .for_each(|(a, s)| *a += c * s);
                zk *= POLE;
                z_mirror /= POLE;
            }
            let norm = (1.0 / (1.0 - z_last * z_last)) as f32;
            let z = POLE as f32;
            buf[..w]
                .iter_mut()
                .zip(acc.iter())
                .for_each(|(c, a)| *c = a * norm);
            for k in 1..m {
                let (done, rest) = buf.split_at_mut(k * w);
                let prev = &done[(k - 1) * w..];
                rest[..w]
                    .iter_mut()
                    .zip(prev)
                    .for_each(|(c, p)| *c += z * p);
            }
            // Anticausal initial value c⁻[m−1] = z/(z²−1) · (c⁺[m−1] + z·c⁺[m−2]).
            let q = (POLE / (POLE * POLE - 1.0)) as f32;
            {
                let (head, last) = buf.split_at_mut((m - 1) * w);
                let before = &head[(m - 2) * w..];
                last.iter_mut()
                    .zip(before)
                    .for_each(|(c, b)| *c = q * (*c + z * b));
            }
            for k in (0..m - 1).rev() {
                let (head, rest) = buf.split_at_mut((k + 1) * w);
                let next = &rest[..w];
                head[k * w..]
                    .iter_mut()
                    .zip(next)
                    .for_each(|(c, n)| *c = z * (n - *c));
            }
        }

        /// Filters along a group of equal-length rows (the line index runs over the rows).
        fn filter_rows(rows: &mut [&mut [f32]], scratch: &mut Scratch) {
            let m = rows.len();
            let w = rows.first().map_or(0, |r| r.len());
            // A one-row group is a constant along the line: nothing to do (and no gain).
            if m < 2 {
                return;
            }
            scratch.lines.clear();
            for row in rows.iter() {
                scratch.lines.extend(row.iter().map(|&v| GAIN * v));
            }
            filter_lanes(&mut scratch.lines, &mut scratch.acc, m, w);
            for (row, src) in rows.iter_mut().zip(scratch.lines.chunks_exact(w)) {
                row.iter_mut().zip(src).for_each(|(d, s)| *d = *s);
            }
        }

        /// Filters along x every row of one z-slab (ny rows of nx): transposed into scratch so
        /// the rows become lanes and the recursion runs vectorised over y.
        fn filter_slab_along_x(slab: &mut [f32], nx: usize, scratch: &mut Scratch) {
            let ny = slab.len() / nx;
            scratch.lines.clear();
            scratch.lines.resize(nx * ny, 0.0);
            for (j, row) in slab.chunks_exact(nx).enumerate() {
                for (i, v) in row.iter().enumerate() {
                    scratch.lines[i * ny + j] = GAIN * *v;
                }
            }
            filter_lanes(&mut scratch.lines, &mut scratch.acc, nx, ny);
            for (j, row) in slab.chunks_exact_mut(nx).enumerate() {
                for (i, v) in row.iter_mut().enumerate() {
                    *v = scratch.lines[i * ny + j];
                }
            }
        }

        /// Turns samples (x fastest, dims all ≥ 1, len = nx·ny·nz) into interpolating cubic
        /// B-spline coefficients in place: x, then y, then z, each pass parallel over its lines,
        /// asking `cancel` before each of the three passes (a pass over a large
        /// volume is a fraction of a second); a cancelled prefilter leaves `data` half filtered.
        pub(super) fn prefilter(
            data: &mut [f32],
            dims: [usize; 3],
            cancel: Cancel<'_>,
        ) -> Result<(), Cancelled> {
            let [nx, ny, _] = dims;
            cancel.check()?;
            if nx > 1 {
                data.par_chunks_mut(nx * ny)
                    .for_each_init(Scratch::default, |s, slab| filter_slab_along_x(slab, nx, s));
            }
            cancel.check()?;
            if ny > 1 {
                // One z-slab holds ny rows: filter along them, vectorised over x.
                data.par_chunks_mut(nx * ny)
                    .for_each_init(Scratch::default, |s, slab| {
                        let mut rows: Vec<&mut [f32]> = slab.chunks_mut(nx).collect();
                        filter_rows(&mut rows, s);
                    });
            }
            cancel.check()?;
            if dims[2] > 1 {
                // Row r = k·ny + j: gather the rows of each j (all k) into one group.
                let mut groups: Vec<Vec<&mut [f32]>> = (0..ny).map(|_| Vec::new()).collect();
                for (r, row) in data.chunks_mut(nx).enumerate() {
                    groups[r % ny].push(row);
                }
                groups
                    .par_iter_mut()
                    .for_each_init(Scratch::default, |s, rows| filter_rows(rows, s));
            }
            Ok(())
        }
    }

    #[test]
    fn the_passes_in_place_give_the_bits_of_copied_lines() {
        // Lines of up to 70 samples read every sample for the causal initial value; of
        // 130 to 300, only those whose weight is not 0 in f32.
        for dims in [
            [1, 1, 1],
            [7, 1, 1],
            [1, 6, 1],
            [1, 1, 5],
            [33, 17, 2],
            [5, 40, 9],
            [19, 3, 70],
            [150, 2, 3],
            [3, 2, 200],
            [4, 130, 2],
            [300, 300, 1],
            [300, 1, 300],
            // Runs of 21 rows along z: the last run of each slab holds 9.
            [100, 30, 4],
            // A run of one row wider than `Z_LANES`, filtered in two blocks of lanes.
            [Z_LANES + 5, 2, 3],
        ] {
            let n = dims.iter().product::<usize>();
            let samples: Vec<f32> = (0..n)
                .map(|i| ((i * 7919) % 101) as f32 * 0.37 - 18.0)
                .collect();
            let mut reference = samples.clone();
            copied_lines::prefilter(&mut reference, dims, Cancel::NEVER).unwrap();
            let mut c = samples;
            prefilter(&mut c, dims, Cancel::NEVER).unwrap();
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&c), bits(&reference), "{dims:?}");
        }
    }

    #[test]
    fn the_tiled_transpose_moves_every_sample_once() {
        for (h, w) in [(1, 1), (4, 4), (3, 5), (8, 12), (9, 7), (32, 257)] {
            let src: Vec<f32> = (0..h * w).map(|i| i as f32).collect();
            let mut dst = vec![-1.0; h * w];
            transpose(&src, w, &mut dst, h);
            for j in 0..h {
                for i in 0..w {
                    assert_eq!(dst[i * h + j], src[j * w + i], "{h}x{w} at ({j}, {i})");
                }
            }
        }
    }

    #[test]
    fn pole_is_sqrt3_minus_2() {
        assert!((POLE - (3f64.sqrt() - 2.0)).abs() < 1e-15);
    }

    #[test]
    fn one_dimensional_lines_interpolate_their_samples() {
        for n in [1usize, 2, 3, 4, 7, 40, 300] {
            let samples: Vec<f32> = (0..n)
                .map(|i| ((i * 7919) % 13) as f32 - 6.0 + 0.1 * i as f32)
                .collect();
            let mut c = samples.clone();
            prefilter(&mut c, [n, 1, 1], Cancel::NEVER).unwrap();
            for (i, s) in samples.iter().enumerate() {
                let v = at_sample(&c, i);
                assert!((v - *s as f64).abs() < 1e-5, "n {n}, i {i}: {v} vs {s}");
            }
        }
    }

    #[test]
    fn every_axis_is_filtered() {
        // The same line along x, y or z gives the same coefficients.
        let line: Vec<f32> = (0..9).map(|i| (i as f32 * 0.7).sin()).collect();
        let mut cx = line.clone();
        prefilter(&mut cx, [9, 1, 1], Cancel::NEVER).unwrap();
        for dims in [[1, 9, 1], [1, 1, 9]] {
            let mut c = line.clone();
            prefilter(&mut c, dims, Cancel::NEVER).unwrap();
            for (a, b) in c.iter().zip(&cx) {
                assert!((a - b).abs() < 1e-7);
            }
        }
    }

    #[test]
    fn a_constant_stays_constant() {
        let mut c = vec![2.5f32; 5 * 4 * 3];
        prefilter(&mut c, [5, 4, 3], Cancel::NEVER).unwrap();
        assert!(c.iter().all(|v| (v - 2.5).abs() < 1e-6));
    }
}
