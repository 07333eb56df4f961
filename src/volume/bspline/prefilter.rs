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

use crate::volume::{Cancel, Cancelled};

/// z = √3 − 2, the pole of the cubic B-spline's inverse filter 6 / (z⁻¹ + 4 + z).
pub const POLE: f64 = -0.267_949_192_431_122_7;
/// (1 − z)(1 − 1/z) = 6: the gain that makes the filter's DC response 1.
const GAIN: f32 = 6.0;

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
pub fn prefilter(data: &mut [f32], dims: [usize; 3], cancel: Cancel<'_>) -> Result<(), Cancelled> {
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
