//! What the rows say: the Pareto front of error against run time, and each lattice
//! against CC at equal sample count and at equal error.
//!
//! The error of a cell is its mean normal error (degrees): it is defined on every hit
//! pixel, is what shading shows, and falls with the sample count on every signal. The
//! errors come from the pixel-centre rays, so antialiasing changes only the run time.

use serde::Serialize;

use super::record::CellResult;

/// The error the front and the comparisons use.
pub fn error_of(r: &CellResult) -> Option<f64> {
    r.normal_mean_deg
}

/// The cells of one signal not beaten by another in both total time and error, fastest
/// first.
pub fn pareto_front<'a>(rows: &[&'a CellResult]) -> Vec<&'a CellResult> {
    let mut sorted: Vec<&CellResult> = rows
        .iter()
        .copied()
        .filter(|r| error_of(r).is_some())
        .collect();
    sorted.sort_by(|a, b| {
        a.total_ms.total_cmp(&b.total_ms).then(
            error_of(a)
                .unwrap_or(0.0)
                .total_cmp(&error_of(b).unwrap_or(0.0)),
        )
    });
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for r in sorted {
        let e = error_of(r).unwrap_or(f64::INFINITY);
        if e < best {
            best = e;
            front.push(r);
        }
    }
    front
}

/// One lattice against CC on one signal with one estimator (the estimators differ so much
/// that a mean over both would hide which lattice wins).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LatticeComparison {
    pub signal: String,
    pub estimator: String,
    pub lattice: String,
    /// Geometric mean over the matched cells (same density and tracer; antialias 1) of error(lattice) / error(CC) at the same sample count.
    pub error_ratio: Option<f64>,
    pub depth_p95_ratio: Option<f64>,
    pub pairs: usize,
    /// Median of samples(lattice) / samples(CC) for the same error, read off the
    /// lattice's error-against-samples curve (log-log interpolation) at each CC point
    /// inside its range; only where both curves fall monotonically (else the same error
    /// is met at several counts and the ratio means nothing). Theory for BCC on a
    /// band-limited signal: 0.71.
    pub samples_ratio_at_equal_error: Option<f64>,
    pub equal_error_points: usize,
}

fn geo_mean(v: &[f64]) -> Option<f64> {
    let v: Vec<f64> = v.iter().copied().filter(|x| *x > 0.0).collect();
    (!v.is_empty()).then(|| (v.iter().map(|x| x.ln()).sum::<f64>() / v.len() as f64).exp())
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

fn same_settings(a: &CellResult, b: &CellResult) -> bool {
    a.estimator == b.estimator && a.tracer == b.tracer && a.antialias == b.antialias
}

/// The samples at which the curve (samples ascending) reaches `error`, if it crosses it.
fn samples_at_error(curve: &[(f64, f64)], error: f64) -> Option<f64> {
    curve.windows(2).find_map(|w| {
        let ((s1, e1), (s2, e2)) = (w[0], w[1]);
        let (lo, hi) = (e1.min(e2), e1.max(e2));
        if !(lo..=hi).contains(&error) || e1 <= 0.0 || e2 <= 0.0 || e1 == e2 {
            return None;
        }
        let f = (error.ln() - e1.ln()) / (e2.ln() - e1.ln());
        Some((s1.ln() + f * (s2.ln() - s1.ln())).exp())
    })
}

/// Whether the error falls strictly with every step up in samples.
fn falls(curve: &[(f64, f64)]) -> bool {
    curve.windows(2).all(|w| w[1].1 < w[0].1)
}

fn curve(rows: &[&CellResult], like: &CellResult, lattice: &str) -> Vec<(f64, f64)> {
    let mut c: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.lattice == lattice && same_settings(r, like))
        .filter_map(|r| Some((r.samples as f64, error_of(r)?)))
        .collect();
    c.sort_by(|a, b| a.0.total_cmp(&b.0));
    c
}

/// `lattice` against CC over one signal's rows with `estimator`.
pub fn compare_with_cc(
    signal: &str,
    estimator: &str,
    rows: &[&CellResult],
    lattice: &str,
) -> LatticeComparison {
    let base: Vec<&CellResult> = rows
        .iter()
        .copied()
        .filter(|r| r.lattice == "cc" && r.antialias == "1" && r.estimator == estimator)
        .collect();
    let (mut ratios, mut depth_ratios, mut sample_ratios) = (Vec::new(), Vec::new(), Vec::new());
    for cc in &base {
        let other = rows
            .iter()
            .find(|r| r.lattice == lattice && r.density == cc.density && same_settings(r, cc));
        if let (Some(o), Some(e_cc)) = (other, error_of(cc)) {
            if let Some(e) = error_of(o) {
                ratios.push(e / e_cc);
            }
            if let (Some(d), Some(d_cc)) = (o.depth_p95, cc.depth_p95) {
                depth_ratios.push(d / d_cc);
            }
        }
        let (c, c_cc) = (curve(rows, cc, lattice), curve(rows, cc, "cc"));
        if let (Some(e_cc), true) = (error_of(cc), falls(&c) && falls(&c_cc)) {
            if let Some(s) = samples_at_error(&c, e_cc) {
                sample_ratios.push(s / cc.samples as f64);
            }
        }
    }
    LatticeComparison {
        signal: signal.to_string(),
        estimator: estimator.to_string(),
        lattice: lattice.to_string(),
        error_ratio: geo_mean(&ratios),
        depth_p95_ratio: geo_mean(&depth_ratios),
        pairs: ratios.len(),
        equal_error_points: sample_ratios.len(),
        samples_ratio_at_equal_error: median(sample_ratios),
    }
}
