//! One row of the results: a cell's settings, its stage times (from the job's stats) and
//! its errors against the analytic truth, and the CSV form of the rows.

use serde::Serialize;

use crate::job::scene::{estimator_name, tracer_name};
use crate::job::stats::JobStats;

use super::matrix::Cell;

/// A finished cell. The errors are `None` when the job failed (`failure` says why) or
/// when no pixel was hit by both the frame and the truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CellResult {
    pub signal: &'static str,
    pub lattice: String,
    pub density: f64,
    pub samples: usize,
    pub estimator: &'static str,
    pub tracer: &'static str,
    pub antialias: String,
    pub resample_ms: f64,
    pub surface_ms: f64,
    /// The frame: ray casting, shading and antialiasing.
    pub render_ms: f64,
    /// resample + surface + render (the truth comparison is not counted).
    pub total_ms: f64,
    pub rays: u64,
    pub steps_mean: f64,
    pub steps_max: u64,
    pub hits: u64,
    pub silhouette_mismatch: Option<f64>,
    pub normal_mean_deg: Option<f64>,
    pub normal_p95_deg: Option<f64>,
    pub depth_p95: Option<f64>,
    pub failure: Option<String>,
}

impl CellResult {
    pub fn new(cell: &Cell, stats: &JobStats) -> Self {
        let t = &stats.timings_ms;
        let errors = stats.errors.filter(|e| e.compared_pixels > 0);
        CellResult {
            samples: stats.samples,
            resample_ms: t.resample,
            surface_ms: t.surface,
            render_ms: t.render,
            total_ms: t.total,
            rays: stats.rays,
            steps_mean: stats.steps_per_ray.mean,
            steps_max: stats.steps_per_ray.max,
            hits: stats.hits,
            silhouette_mismatch: errors.map(|e| e.silhouette_mismatch),
            normal_mean_deg: errors.map(|e| e.normal_mean_deg),
            normal_p95_deg: errors.map(|e| e.normal_p95_deg),
            depth_p95: errors.map(|e| e.depth_p95),
            ..Self::failed(cell, String::new())
        }
    }

    /// A cell whose job returned an error.
    pub fn failed(cell: &Cell, why: String) -> Self {
        CellResult {
            signal: cell.signal.name(),
            lattice: cell.lattice.to_string(),
            density: cell.density,
            samples: 0,
            estimator: estimator_name(cell.estimator),
            tracer: tracer_name(cell.tracer),
            antialias: cell.antialias.to_string(),
            resample_ms: 0.0,
            surface_ms: 0.0,
            render_ms: 0.0,
            total_ms: 0.0,
            rays: 0,
            steps_mean: 0.0,
            steps_max: 0,
            hits: 0,
            silhouette_mismatch: None,
            normal_mean_deg: None,
            normal_p95_deg: None,
            depth_p95: None,
            failure: (!why.is_empty()).then_some(why),
        }
    }

    /// A short name of the cell's settings.
    pub fn label(&self) -> String {
        format!(
            "{} {} ρ{} {} {} aa{}",
            self.signal, self.lattice, self.density, self.estimator, self.tracer, self.antialias
        )
    }
}

const CSV_HEADER: &str = "signal,lattice,density,samples,estimator,tracer,antialias,\
resample_ms,surface_ms,render_ms,total_ms,rays,steps_mean,steps_max,hits,\
silhouette_mismatch,normal_mean_deg,normal_p95_deg,depth_p95,failure";

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// The rows as CSV (header first; a missing error is an empty field).
pub fn to_csv(rows: &[CellResult]) -> String {
    let mut out = String::from(CSV_HEADER);
    out.push('\n');
    for r in rows {
        let failure = r
            .failure
            .as_deref()
            .map(|f| format!("\"{}\"", f.replace('"', "\"\"")))
            .unwrap_or_default();
        let fields = [
            r.signal.to_string(),
            r.lattice.clone(),
            r.density.to_string(),
            r.samples.to_string(),
            r.estimator.to_string(),
            r.tracer.to_string(),
            r.antialias.clone(),
            format!("{:.3}", r.resample_ms),
            format!("{:.3}", r.surface_ms),
            format!("{:.3}", r.render_ms),
            format!("{:.3}", r.total_ms),
            r.rays.to_string(),
            format!("{:.3}", r.steps_mean),
            r.steps_max.to_string(),
            r.hits.to_string(),
            opt(r.silhouette_mismatch),
            opt(r.normal_mean_deg),
            opt(r.normal_p95_deg),
            opt(r.depth_p95),
            failure,
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}
