//! Errors of a rendered frame against the analytic truth of a synthetic volume: for every
//! pixel's centre ray the exact first hit of the iso-surface (closed by the world box).

use rayon::prelude::*;
use serde::Serialize;

use crate::geometry::dot;
use crate::render::{Camera, Frame};
use crate::volume::synthetic::AnalyticField;

/// CONTRACT.md's `errors`: silhouette mismatch as a fraction of the pixels that either
/// side hits; normal errors in degrees and depth errors in world units over the pixels
/// both hit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameErrors {
    pub silhouette_mismatch: f64,
    pub normal_mean_deg: f64,
    pub normal_p95_deg: f64,
    pub depth_mean: f64,
    pub depth_p95: f64,
    pub compared_pixels: usize,
}

fn p95(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * 0.95).round() as usize]
}

/// The comparisons of one or more frames with the truth, pooled: the errors of a job of
/// several views are those of all its frames' pixels taken together, as of one image.
#[derive(Debug, Default)]
pub struct ErrorTally {
    frames: usize,
    either: usize,
    mismatch: usize,
    angles: Vec<f64>,
    depths: Vec<f64>,
}

impl ErrorTally {
    /// Adds a frame's pixels (its depth and normal buffers are required: false without).
    pub fn add(
        &mut self,
        frame: &Frame,
        camera: &Camera,
        field: &dyn AnalyticField,
        iso: f64,
    ) -> bool {
        let (Some(depth), Some(normal)) = (frame.depth.as_ref(), frame.normal.as_ref()) else {
            return false;
        };
        let w = frame.width as usize;
        let per_pixel: Vec<(bool, bool, f64, f64)> = (0..depth.len())
            .into_par_iter()
            .map(|k| {
                let ray = camera.pixel_ray((k % w) as u32, (k / w) as u32);
                let truth = field.intersect_at(iso, ray.origin, ray.direction, 0.0, f64::INFINITY);
                let ours = depth[k].is_finite();
                match truth {
                    Some(t) if ours => {
                        let n = normal[k].map(|c| c as f64);
                        let cos = dot(n, t.normal);
                        let angle = cos.clamp(-1.0, 1.0).acos().to_degrees();
                        (true, true, angle, (depth[k] as f64 - t.t).abs())
                    }
                    Some(_) => (false, true, 0.0, 0.0),
                    None => (ours, false, 0.0, 0.0),
                }
            })
            .collect();
        self.frames += 1;
        self.either += per_pixel.iter().filter(|p| p.0 || p.1).count();
        self.mismatch += per_pixel.iter().filter(|p| p.0 != p.1).count();
        for p in per_pixel.iter().filter(|p| p.0 && p.1) {
            self.angles.push(p.2);
            self.depths.push(p.3);
        }
        true
    }

    /// The errors over every frame added; None when none was.
    pub fn finish(mut self) -> Option<FrameErrors> {
        if self.frames == 0 {
            return None;
        }
        let mean = |v: &[f64]| {
            if v.is_empty() {
                0.0
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        };
        Some(FrameErrors {
            silhouette_mismatch: if self.either == 0 {
                0.0
            } else {
                self.mismatch as f64 / self.either as f64
            },
            normal_mean_deg: mean(&self.angles),
            depth_mean: mean(&self.depths),
            normal_p95_deg: p95(&mut self.angles),
            depth_p95: p95(&mut self.depths),
            compared_pixels: self.angles.len(),
        })
    }
}

/// Compares the frame's depth and normal buffers (both required) with the truth.
pub fn frame_errors(
    frame: &Frame,
    camera: &Camera,
    field: &dyn AnalyticField,
    iso: f64,
) -> Option<FrameErrors> {
    let mut tally = ErrorTally::default();
    if !tally.add(frame, camera, field, iso) {
        return None;
    }
    tally.finish()
}
