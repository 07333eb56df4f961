//! The exact Voronoi cell walk ("supercover"): every cell the real ray passes through, in
//! order. From the cell of p the ray leaves through the face n with n·d > 0 and the
//! smallest t = (p·n + |n|²/2 − o·n)/(n·d). Only the faces with n·d > 0 can ever be exits,
//! so they are picked once per ray; each step moves to a face neighbour with n·d > 0, so
//! p·d grows strictly and no cell repeats.

use crate::geometry::{add_i, dot_i, dot_if};

use super::line::{ray_start, RaySpan, RayStart};
use super::{LatticeError, LatticeKind, TracePoint};

/// At most 7 faces of a BCC cell face forwards (6 for FCC, 3 for CC).
const MAX_FORWARD: usize = 7;

#[derive(Debug, Clone)]
pub struct CellWalk {
    /// Forward face normals.
    normals: [[i64; 3]; MAX_FORWARD],
    /// 1/(n·d) per forward face.
    inv_nd: [f64; MAX_FORWARD],
    /// |n|²/2 − o·n per forward face, o the start position relative to the start point.
    offset: [f64; MAX_FORWARD],
    /// (p − p0)·n per forward face: exact integers, updated by additions.
    pn: [f64; MAX_FORWARD],
    /// n_j·n_i for forward faces j, i.
    dots: [[f64; MAX_FORWARD]; MAX_FORWARD],
    count: usize,
    point: [i64; 3],
    span: RaySpan,
    steps: u64,
    max_steps: u64,
    started: bool,
}

impl CellWalk {
    /// The walk along origin + t·dir for t in [t0, t1] (lattice units).
    pub fn new(
        kind: LatticeKind,
        origin: [f64; 3],
        dir: [f64; 3],
        t0: f64,
        t1: f64,
    ) -> Result<Self, LatticeError> {
        let RayStart {
            x0,
            p0,
            dir: d,
            span,
        } = ray_start(kind, origin, dir, t0, t1)?;
        let o = [
            x0[0] - p0[0] as f64,
            x0[1] - p0[1] as f64,
            x0[2] - p0[2] as f64,
        ];
        let mut w = CellWalk {
            normals: [[0; 3]; MAX_FORWARD],
            inv_nd: [0.0; MAX_FORWARD],
            offset: [0.0; MAX_FORWARD],
            pn: [0.0; MAX_FORWARD],
            dots: [[0.0; MAX_FORWARD]; MAX_FORWARD],
            count: 0,
            point: p0,
            span,
            steps: 0,
            max_steps: 8,
            started: false,
        };
        for &n in kind.faces() {
            let nd = dot_if(n, d);
            if nd > 0.0 {
                let i = w.count;
                w.normals[i] = n;
                w.inv_nd[i] = 1.0 / nd;
                w.offset[i] = dot_i(n, n) as f64 / 2.0 - dot_if(n, o);
                // Face planes of one family are `spacing` apart in x·n: the walk crosses
                // at most |Δ·n|/spacing + 1 of them.
                w.max_steps += (span.end * nd / kind.face_plane_spacing(n)).ceil() as u64 + 2;
                w.count += 1;
            }
        }
        for j in 0..w.count {
            for i in 0..w.count {
                w.dots[j][i] = dot_i(w.normals[j], w.normals[i]) as f64;
            }
        }
        Ok(w)
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }
}

impl Iterator for CellWalk {
    type Item = TracePoint;

    #[inline]
    fn next(&mut self) -> Option<TracePoint> {
        if !self.started {
            self.started = true;
            return Some(TracePoint {
                point: self.point,
                t: self.span.t0,
            });
        }
        if self.steps >= self.max_steps {
            return None;
        }
        let mut best = 0;
        let mut best_t = f64::INFINITY;
        for i in 0..self.count {
            let t = (self.pn[i] + self.offset[i]) * self.inv_nd[i];
            if t < best_t {
                best_t = t;
                best = i;
            }
        }
        // A face reached exactly at the end leads to a cell that only touches the end point.
        if best_t >= self.span.end {
            return None;
        }
        let row = &self.dots[best][..self.count];
        for (pn, step) in self.pn[..self.count].iter_mut().zip(row) {
            *pn += step;
        }
        let n = self.normals[best];
        self.point = add_i(self.point, n);
        self.steps += 1;
        Some(TracePoint {
            point: self.point,
            t: self.span.ray_t(best_t),
        })
    }
}
