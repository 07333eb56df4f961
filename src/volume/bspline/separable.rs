//! Separable evaluation of a spline on a Cartesian product grid of world positions
//! (x_i, y_j, z_k): three 1-D passes over the coefficients (x, then y, then z) with the
//! four weights of every output coordinate precomputed per axis. Each pass costs 4
//! multiply-adds per output instead of 64 for the full tensor product, and the value and
//! the three gradient components share the intermediate passes:
//!   X pass: v = Σ wx·c, dx = Σ dwx·c                 (per input slice, into scratch)
//!   Y pass: V = Σ wy·v, Gx = Σ wy·dx, Gy = Σ dwy·v   (per input slice, kept)
//!   Z pass: value = Σ wz·V, ∂x = Σ wz·Gx, ∂y = Σ wz·Gy, ∂z = Σ dwz·V.

use rayon::prelude::*;

use super::kernel::pad_mirrored;
use super::{BSpline, Tap};
use crate::volume::{Cancel, Cancelled, VolumeError};

/// The output coordinates of a product grid, as taps per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct ProductGrid {
    taps: [Vec<Tap>; 3],
}

impl ProductGrid {
    /// The grid of world positions start[a] + step[a]·i, i < dims[a], for `spline`
    /// (positions outside its box are clamped as in `BSpline::value_and_gradient`).
    pub fn new(spline: &BSpline, start: [f64; 3], step: [f64; 3], dims: [usize; 3]) -> Self {
        let taps = [0, 1, 2].map(|a| {
            (0..dims[a])
                .map(|i| spline.axis_tap(a, start[a] + step[a] * i as f64))
                .collect()
        });
        ProductGrid { taps }
    }

    pub fn dims(&self) -> [usize; 3] {
        [0, 1, 2].map(|a| self.taps[a].len())
    }

    /// The taps of axis `a`, one per output coordinate.
    pub fn taps(&self, a: usize) -> &[Tap] {
        &self.taps[a]
    }

    /// Number of output points.
    pub fn len(&self) -> usize {
        self.dims().iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Bytes of the intermediate arrays `evaluate_product_grid` allocates for `spline`
    /// (the Y-pass results of every input slice; the per-thread scratch is extra and small).
    pub fn working_bytes(&self, spline: &BSpline, with_gradient: bool) -> usize {
        let [mx, my, _] = self.dims();
        let arrays = if with_gradient { 3 } else { 1 };
        arrays * mx * my * spline.dims()[2] * std::mem::size_of::<f32>()
    }
}

/// out = Σ_q w[q]·src[q], element-wise.
#[inline]
pub(super) fn combine4(out: &mut [f32], src: [&[f32]; 4], w: [f32; 4]) {
    let n = out.len();
    let [a, b, c, d] = src.map(|s| &s[..n]);
    for ((((o, a), b), c), d) in out.iter_mut().zip(a).zip(b).zip(c).zip(d) {
        *o = w[0] * a + w[1] * b + w[2] * c + w[3] * d;
    }
}

/// The four length-`len` rows of `buf` that a tap reads.
#[inline]
fn rows<'a>(buf: &'a [f32], tap: &Tap, len: usize) -> [&'a [f32]; 4] {
    tap.index.map(|i| &buf[i * len..(i + 1) * len])
}

/// Per-thread scratch of the X pass (value and x-derivative) or the Z pass (gradient).
#[derive(Default)]
struct Scratch {
    a: Vec<f32>,
    b: Vec<f32>,
    c: Vec<f32>,
}

/// X then Y pass over input slice `k`: fills `v` (my × mx) and, with a gradient, `g`
/// ([Gx | Gy], 2 × my × mx).
fn xy_pass(
    spline: &BSpline,
    grid: &ProductGrid,
    k: usize,
    s: &mut Scratch,
    v: &mut [f32],
    g: Option<&mut [f32]>,
) {
    let [nx, ny, _] = spline.dims;
    let mx = grid.taps[0].len();
    let slice = &spline.coefficients[k * nx * ny..(k + 1) * nx * ny];
    let with_gradient = g.is_some();
    s.a.resize(ny * mx, 0.0);
    s.b.resize(if with_gradient { ny * mx } else { 0 }, 0.0);
    // Each row is mirror-padded once so every tap reads four consecutive entries.
    for (j, row) in slice.chunks_exact(nx).enumerate() {
        pad_mirrored(row, &mut s.c);
        let padded = s.c.as_slice();
        let xv = &mut s.a[j * mx..(j + 1) * mx];
        if with_gradient {
            let xd = &mut s.b[j * mx..(j + 1) * mx];
            for ((v, d), t) in xv.iter_mut().zip(xd.iter_mut()).zip(&grid.taps[0]) {
                let c = &padded[t.cell..t.cell + 4];
                *v = t.w[0] * c[0] + t.w[1] * c[1] + t.w[2] * c[2] + t.w[3] * c[3];
                *d = t.dw[0] * c[0] + t.dw[1] * c[1] + t.dw[2] * c[2] + t.dw[3] * c[3];
            }
        } else {
            for (v, t) in xv.iter_mut().zip(&grid.taps[0]) {
                let c = &padded[t.cell..t.cell + 4];
                *v = t.w[0] * c[0] + t.w[1] * c[1] + t.w[2] * c[2] + t.w[3] * c[3];
            }
        }
    }
    for (out, t) in v.chunks_exact_mut(mx).zip(&grid.taps[1]) {
        combine4(out, rows(&s.a, t, mx), t.w);
    }
    if let Some(g) = g {
        let (gx, gy) = g.split_at_mut(v.len());
        for ((ox, oy), t) in gx
            .chunks_exact_mut(mx)
            .zip(gy.chunks_exact_mut(mx))
            .zip(&grid.taps[1])
        {
            combine4(ox, rows(&s.b, t, mx), t.w);
            combine4(oy, rows(&s.a, t, mx), t.dw);
        }
    }
}

/// Evaluates `spline` at every point of `grid` into `values` (x fastest, `grid.len()`
/// long) and, when given, its world-unit gradient into `gradient` (same length).
/// Parallel over input slices for the X and Y passes, over output slices for the Z pass;
/// `cancel` is asked once per slice.
pub fn evaluate_product_grid(
    spline: &BSpline,
    grid: &ProductGrid,
    values: &mut [f32],
    gradient: Option<&mut [[f32; 3]]>,
    cancel: Cancel<'_>,
) -> Result<(), VolumeError> {
    let n = grid.len();
    let lengths_ok = values.len() == n && gradient.as_ref().is_none_or(|g| g.len() == n);
    if !lengths_ok {
        return Err(VolumeError::Invalid(format!(
            "output buffers of {} values and {:?} gradients for a product grid of {n} points: \
             expected {n} each",
            values.len(),
            gradient.as_ref().map(|g| g.len())
        )));
    }
    if n == 0 {
        return Ok(());
    }
    let [mx, my, _] = grid.dims();
    let nz = spline.dims[2];
    let slab = mx * my;
    let mut v = vec![0.0f32; slab * nz];
    match gradient {
        None => {
            v.par_chunks_mut(slab).enumerate().try_for_each_init(
                Scratch::default,
                |s, (k, vk)| {
                    cancel.check()?;
                    xy_pass(spline, grid, k, s, vk, None);
                    Ok::<(), Cancelled>(())
                },
            )?;
            values
                .par_chunks_mut(slab)
                .zip(&grid.taps[2])
                .try_for_each(|(out, t)| {
                    cancel.check()?;
                    combine4(out, rows(&v, t, slab), t.w);
                    Ok::<(), Cancelled>(())
                })?;
        }
        Some(gradient) => {
            let mut g = vec![0.0f32; 2 * slab * nz];
            v.par_chunks_mut(slab)
                .zip(g.par_chunks_mut(2 * slab))
                .enumerate()
                .try_for_each_init(Scratch::default, |s, (k, (vk, gk))| {
                    cancel.check()?;
                    xy_pass(spline, grid, k, s, vk, Some(gk));
                    Ok::<(), Cancelled>(())
                })?;
            values
                .par_chunks_mut(slab)
                .zip(gradient.par_chunks_mut(slab))
                .zip(&grid.taps[2])
                .try_for_each_init(Scratch::default, |s, ((out, grad), t)| {
                    cancel.check()?;
                    combine4(out, rows(&v, t, slab), t.w);
                    for buf in [&mut s.a, &mut s.b, &mut s.c] {
                        buf.resize(slab, 0.0);
                    }
                    let gx = t.index.map(|i| &g[2 * i * slab..(2 * i + 1) * slab]);
                    let gy = t.index.map(|i| &g[(2 * i + 1) * slab..(2 * i + 2) * slab]);
                    combine4(&mut s.a, gx, t.w);
                    combine4(&mut s.b, gy, t.w);
                    combine4(&mut s.c, rows(&v, t, slab), t.dw);
                    for (o, ((x, y), z)) in grad.iter_mut().zip(s.a.iter().zip(&s.b).zip(&s.c)) {
                        *o = [*x, *y, *z];
                    }
                    Ok::<(), Cancelled>(())
                })?;
        }
    }
    Ok(())
}
