//! Ghost coefficients beyond the box: every coset line of values is extended `MARGIN`
//! entries past each end by point reflection through its end value, g[−j] = 2·v[0] −
//! v[j], one axis after another. A linear function extends to itself.

use crate::lattice::Coset;

/// Ghost entries per side and axis: the taps of any position in the box reach at most
/// two coefficients past a coset's end points.
pub(super) const MARGIN: usize = 2;

/// The coset `c` grown by `MARGIN` entries per side (cube side = `stride` lattice units),
/// stored at `base`.
pub(super) fn padded(c: &Coset, stride: i64, base: usize) -> Coset {
    Coset {
        first: c.first.map(|f| f - MARGIN as i64 * stride),
        dims: c.dims.map(|n| n + 2 * MARGIN),
        base,
    }
}

/// For every x row of the inside of a coset of `dims` (all ≥ 1): its start in the padded
/// array and in the inside array.
pub(super) fn inside_rows(dims: [usize; 3]) -> impl Iterator<Item = (usize, usize)> {
    let p = dims.map(|n| n + 2 * MARGIN);
    (0..dims[2]).flat_map(move |k| {
        (0..dims[1]).map(move |j| {
            let padded = ((k + MARGIN) * p[1] + j + MARGIN) * p[0] + MARGIN;
            (padded, (k * dims[1] + j) * dims[0])
        })
    })
}

/// Writes `scale` × `inside` (a coset of `dims`, x fastest) into the inside of `out` (its
/// padded array) and the point-reflected ghosts around it.
pub(super) fn extend(inside: &[f64], dims: [usize; 3], scale: f64, out: &mut [f64]) {
    let p = dims.map(|n| n + 2 * MARGIN);
    for (at, from) in inside_rows(dims) {
        for (o, v) in out[at..at + dims[0]]
            .iter_mut()
            .zip(&inside[from..from + dims[0]])
        {
            *o = scale * v;
        }
    }
    let step = [1, p[0], p[0] * p[1]];
    // Axis a's lines run over the inside of the later axes and all of the earlier ones
    // (already extended), so corners and edges are reflections of reflections.
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        let span = |axis: usize| {
            if axis < a {
                0..p[axis]
            } else {
                MARGIN..MARGIN + dims[axis]
            }
        };
        for ib in span(b) {
            for ic in span(c) {
                let origin = ib * step[b] + ic * step[c];
                reflect_line(out, origin, step[a], dims[a]);
            }
        }
    }
}

/// Fills the ghosts of one line of n inside values (stored from entry MARGIN on, `step`
/// apart, starting at `origin`).
fn reflect_line(out: &mut [f64], origin: usize, step: usize, n: usize) {
    let at = |k: usize| origin + k * step;
    let (first, last) = (MARGIN, MARGIN + n - 1);
    for j in 1..=MARGIN {
        // Lines shorter than a reflection reuse their far end.
        let r = j.min(n - 1);
        out[at(first - j)] = 2.0 * out[at(first)] - out[at(first + r)];
        out[at(last + j)] = 2.0 * out[at(last)] - out[at(last - r)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_function_extends_to_itself_and_inside_values_are_kept() {
        let dims = [4, 3, 5];
        let f = |i: f64, j: f64, k: f64| 0.5 + 2.0 * i - 1.5 * j + 0.25 * k;
        let mut inside = Vec::new();
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    inside.push(f(i as f64, j as f64, k as f64));
                }
            }
        }
        let p = dims.map(|n| n + 2 * MARGIN);
        let mut out = vec![f64::NAN; p.iter().product()];
        extend(&inside, dims, 0.5, &mut out);
        let m = MARGIN as f64;
        for k in 0..p[2] {
            for j in 0..p[1] {
                for i in 0..p[0] {
                    let want = 0.5 * f(i as f64 - m, j as f64 - m, k as f64 - m);
                    let got = out[(k * p[1] + j) * p[0] + i];
                    assert!((got - want).abs() < 1e-12, "({i},{j},{k}): {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn short_lines_extend_without_reading_past_their_end() {
        for n in [1, 2] {
            let dims = [n, 1, 1];
            let inside: Vec<f64> = (0..n).map(|i| 3.0 + i as f64).collect();
            let p = dims.map(|d| d + 2 * MARGIN);
            let mut out = vec![f64::NAN; p.iter().product()];
            extend(&inside, dims, 1.0, &mut out);
            assert!(out.iter().all(|v| v.is_finite()), "n {n}: {out:?}");
        }
    }
}
