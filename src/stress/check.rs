//! What every stress case checks on a finished job: the buffers and stats hold no NaN or
//! infinity (depth may be +∞ where the centre ray missed), the tracer's steps stay under a
//! bound set by the box and the lattice, and the hits and errors are within the case's
//! tolerance.

use crate::geometry::length;
use crate::job::{JobOutput, VolumeInput};
use crate::render::Frame;

/// Which pixels must be hit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Hits {
    /// Any number, none included.
    Any,
    /// No pixel: nothing is object.
    None,
    /// At least this fraction of the pixels' centre rays.
    AtLeast(f64),
}

/// The tolerance of a rendering case. The error bounds apply when the job compared with
/// the analytic truth (synthetic volumes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    pub hits: Hits,
    pub normal_mean_deg: f64,
    pub silhouette: f64,
    pub depth_p95: f64,
}

impl Tolerance {
    /// Sanity only: no bound on hits or errors.
    pub const LOOSE: Tolerance = Tolerance {
        hits: Hits::Any,
        normal_mean_deg: f64::INFINITY,
        silhouette: f64::INFINITY,
        depth_p95: f64::INFINITY,
    };

    pub fn with_hits(self, hits: Hits) -> Tolerance {
        Tolerance { hits, ..self }
    }
}

/// Steps a ray may take: `STEPS_PER_CUBE_SIDE` per cube side of the box diagonal (a
/// line through the box visits under two points per cube side on every lattice, the walk
/// a few more), plus `STEPS_SLACK` for the hit's refinement.
pub const STEPS_PER_CUBE_SIDE: f64 = 8.0;
pub const STEPS_SLACK: f64 = 64.0;

/// The step bound of a job over `input`, from its stats' lattice spacing.
pub fn step_bound(input: &VolumeInput, spacing: f64) -> f64 {
    let w = input.world_max();
    let diagonal = length(w);
    STEPS_PER_CUBE_SIDE * diagonal / spacing + STEPS_SLACK
}

/// Problems with the job's output (empty: it passed).
pub fn check_output(output: &JobOutput, input: &VolumeInput, tol: &Tolerance) -> Vec<String> {
    let mut problems = Vec::new();
    let mut pixels = 0;
    for frame in &output.frames {
        pixels += frame.width as usize * frame.height as usize;
        problems.extend(frame_problems(frame));
    }
    problems.extend(stats_problems(output));
    let stats = &output.stats;
    let bound = step_bound(input, stats.lattice.spacing);
    if stats.steps_per_ray.max as f64 > bound {
        problems.push(format!(
            "a ray took {} steps, over the bound {bound:.0}",
            stats.steps_per_ray.max
        ));
    }
    let hit_fraction = stats.hits as f64 / pixels.max(1) as f64;
    match tol.hits {
        Hits::Any => {}
        Hits::None if stats.hits > 0 => {
            problems.push(format!("{} pixels hit, expected none", stats.hits))
        }
        Hits::AtLeast(f) if hit_fraction < f => problems.push(format!(
            "{:.3} of the pixels hit, expected at least {f}",
            hit_fraction
        )),
        _ => {}
    }
    if let Some(e) = &stats.errors {
        let over = [
            ("normal_mean_deg", e.normal_mean_deg, tol.normal_mean_deg),
            ("silhouette_mismatch", e.silhouette_mismatch, tol.silhouette),
            ("depth_p95", e.depth_p95, tol.depth_p95),
        ];
        for (name, value, limit) in over {
            if value.is_nan() || value > limit {
                problems.push(format!("{name} = {value:.4}, over the tolerance {limit}"));
            }
        }
    }
    problems
}

/// Problems with one frame's buffers.
fn frame_problems(frame: &Frame) -> Vec<String> {
    let mut problems = Vec::new();
    let pixels = frame.width as usize * frame.height as usize;
    if frame.color.len() != pixels {
        problems.push(format!(
            "colour has {} pixels, expected {pixels}",
            frame.color.len()
        ));
    }
    if let Some(depth) = &frame.depth {
        if let Some((k, d)) = depth
            .iter()
            .enumerate()
            .find(|(_, d)| d.is_nan() || **d < 0.0 || **d == f32::NEG_INFINITY)
        {
            problems.push(format!("depth[{k}] = {d}: expected ≥ 0, finite or +inf"));
        }
        if let Some(normal) = &frame.normal {
            let bad = depth.iter().zip(normal).enumerate().find(|(_, (d, n))| {
                let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                if d.is_finite() {
                    (len - 1.0).abs().is_nan() || (len - 1.0).abs() >= 1e-3
                } else {
                    **n != [0.0; 3]
                }
            });
            if let Some((k, (d, n))) = bad {
                problems.push(format!(
                    "normal[{k}] = {n:?} at depth {d}: expected a unit normal at a hit, 0 at a miss"
                ));
            }
        }
    }
    problems
}

/// Every number in stats.json must be finite: serde_json writes NaN and ±∞ as null.
fn stats_problems(output: &JobOutput) -> Vec<String> {
    let value = match serde_json::to_value(&output.stats) {
        Ok(v) => v,
        Err(e) => return vec![format!("stats do not serialise: {e}")],
    };
    let mut nulls = Vec::new();
    find_nulls(&value, "stats", &mut nulls);
    nulls
        .into_iter()
        .map(|path| format!("{path} is not a finite number"))
        .collect()
}

fn find_nulls(v: &serde_json::Value, path: &str, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Null => out.push(path.to_string()),
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                find_nulls(x, &format!("{path}[{i}]"), out);
            }
        }
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                find_nulls(x, &format!("{path}.{k}"), out);
            }
        }
        _ => {}
    }
}
