//! The paper's discrete line (section 5). A direction d = a·A + b·B + c·C in its cone is
//! traced by steps along A, B and C only; after k_A, k_B, k_C steps the next step is the
//! X with the smallest (k_X + ½ − o_X)/n_X (o the start offset in the cone basis, n the
//! coefficients): a three-way DDA in the cone's skewed basis. The inner loop is one
//! three-way comparison and one addition per step.

use crate::geometry::{add_i, sub, sub_i};

use super::cone::{decompose, decompose_integer, Cone};
use super::placement::{check_finite, check_range, nearest};
use super::{LatticeError, LatticeKind, TracePoint};

/// The stepping rule shared by both forms of the line: three keys (the parameter of the
/// next step along each cone vector) and their increments. Picks the smallest key, ties to
/// the lower index, and advances it by one addition.
#[derive(Debug, Clone, Copy)]
struct ConeDda<K> {
    keys: [K; 3],
    incs: [K; 3],
}

impl<K: Copy + PartialOrd + std::ops::Add<Output = K>> ConeDda<K> {
    /// Picks the axis of the smallest key (ties to the lower index), moves that key on by
    /// its increment, and returns the axis and the key it had. Written with selects and
    /// constant indices only: the winner is unpredictable (a branch would mispredict about
    /// every other step), and constant indices let the keys live in registers.
    #[inline(always)]
    fn step(&mut self) -> (usize, K) {
        let [k0, k1, k2] = self.keys;
        let b01 = k1 < k0;
        let m01 = if b01 { k1 } else { k0 };
        let b2 = k2 < m01;
        let key = if b2 { k2 } else { m01 };
        let (is0, is1) = (!b01 & !b2, b01 & !b2);
        self.keys = [
            if is0 { k0 + self.incs[0] } else { k0 },
            if is1 { k1 + self.incs[1] } else { k1 },
            if b2 { k2 + self.incs[2] } else { k2 },
        ];
        (if b2 { 2 } else { b01 as usize }, key)
    }
}

/// The step vector of axis x, chosen with selects (see `ConeDda::step`).
#[inline(always)]
fn pick(steps: &[[i64; 3]; 3], x: usize) -> [i64; 3] {
    let (a, b, c) = (steps[0], steps[1], steps[2]);
    let s01 = if x == 1 { b } else { a };
    if x == 2 {
        c
    } else {
        s01
    }
}

/// The paper's line along a ray with a real origin, for the renderer: an iterator over the
/// lattice points from the cell holding origin + t0·dir until the ray parameter passes t1,
/// with a hard step bound. Positions and directions are in lattice units.
#[derive(Debug, Clone)]
pub struct DiscreteLine {
    cone: Cone,
    dda: ConeDda<f64>,
    point: [i64; 3],
    span: RaySpan,
    steps: u64,
    max_steps: u64,
    started: bool,
}

/// Reduces a ray direction to max |d_i| = 1 so that coefficients are O(1) whatever its
/// scale (subnormal or huge); returns the scaled direction and the scale.
pub(crate) fn normalise_direction(dir: [f64; 3]) -> Result<([f64; 3], f64), LatticeError> {
    check_finite("direction", dir)?;
    let m = dir.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    if m == 0.0 {
        return Err(LatticeError::ZeroDirection);
    }
    Ok((dir.map(|c| c / m), m))
}

/// Where a traced ray starts, shared by both tracers.
pub(crate) struct RayStart {
    /// The start position origin + t0·dir.
    pub x0: [f64; 3],
    /// The lattice point whose cell holds x0.
    pub p0: [i64; 3],
    /// The direction scaled to max |d_i| = 1.
    pub dir: [f64; 3],
    pub span: RaySpan,
}

/// The interval of a ray a tracer covers, in the tracer's "line parameter" (the ray
/// parameter from t0 in units of the scaled direction), and the way back to the caller's t.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RaySpan {
    pub t0: f64,
    /// Line parameter at which the trace ends.
    pub end: f64,
    /// Ray parameter per line parameter (1 / max |dir_i|).
    pub per_line: f64,
}

impl RaySpan {
    /// The caller's ray parameter at line parameter `line_t` (clamped to the start).
    #[inline(always)]
    pub fn ray_t(&self, line_t: f64) -> f64 {
        self.t0 + line_t.max(0.0) * self.per_line
    }
}

/// Validates a ray and finds where its trace starts.
pub(crate) fn ray_start(
    kind: LatticeKind,
    origin: [f64; 3],
    dir: [f64; 3],
    t0: f64,
    t1: f64,
) -> Result<RayStart, LatticeError> {
    check_finite("origin", origin)?;
    let (d, m) = normalise_direction(dir)?;
    if !t0.is_finite() || t1.is_nan() {
        return Err(LatticeError::NotFinite {
            what: "ray interval",
            value: [t0, t1, 0.0],
        });
    }
    let x0 = [
        origin[0] + t0 * dir[0],
        origin[1] + t0 * dir[1],
        origin[2] + t0 * dir[2],
    ];
    check_range(x0)?;
    let p0 = nearest(kind, x0);
    // The interval can be open-ended; the box bound below keeps the walk finite.
    let length = ((t1 - t0) * m).clamp(0.0, 4.0 * super::MAX_COORD);
    Ok(RayStart {
        x0,
        p0,
        dir: d,
        span: RaySpan {
            t0,
            end: length,
            per_line: 1.0 / m,
        },
    })
}

impl DiscreteLine {
    /// The line along origin + t·dir for t in [t0, t1] (lattice units). `t1` may be
    /// infinite only if the caller bounds the iteration; the step bound is then the
    /// lattice-coordinate range limit. Inlined: built in place, not copied out of a
    /// `Result` once per ray.
    #[inline(always)]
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
        let dec = decompose(kind, d);
        let off = [
            x0[0] - p0[0] as f64,
            x0[1] - p0[1] as f64,
            x0[2] - p0[2] as f64,
        ];
        let o = dec.coordinates(off);
        let mut keys = [f64::INFINITY; 3];
        let mut incs = [f64::INFINITY; 3];
        for x in 0..3 {
            let n = dec.coeffs[x];
            if n > 0.0 {
                keys[x] = (0.5 - o[x]) / n;
                incs[x] = 1.0 / n;
            }
        }
        // Steps along X by line parameter T number at most T·n_X + o_X + 3/2; |o_X| < 2.
        let sum: f64 = dec.coeffs.iter().sum();
        let max_steps = (span.end * sum).ceil() as u64 + 12;
        Ok(DiscreteLine {
            cone: dec.cone,
            dda: ConeDda { keys, incs },
            point: p0,
            span,
            steps: 0,
            max_steps,
            started: false,
        })
    }

    pub fn cone(&self) -> Cone {
        self.cone
    }

    /// Steps taken so far (points yielded minus one).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The hard step bound of this trace.
    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }
}

impl Iterator for DiscreteLine {
    type Item = TracePoint;

    #[inline(always)]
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
        // The step's key is the smallest: past the end it ends the line, and as keys only
        // grow, every later call ends it too.
        let (x, key) = self.dda.step();
        if key >= self.span.end {
            return None;
        }
        let s = pick(&self.cone.steps, x);
        self.point = add_i(self.point, s);
        self.steps += 1;
        Some(TracePoint {
            point: self.point,
            t: self.span.ray_t(key),
        })
    }
}

/// The largest coefficient a lattice segment may have: keeps the exact i64 keys below 2^62.
const MAX_SEGMENT_COEFF: i64 = 1 << 20;

/// The paper's line between two lattice points P and Q with exact integer arithmetic:
/// n_A, n_B, n_C steps (Q − P in the cone basis), the next step the X with the smallest
/// (2k_X + 1)/n_X, compared as (2k_X + 1)·Π_{Y≠X} n_Y and advanced by additions.
/// It ends exactly at Q. Ties go to the lower cone vector.
#[derive(Debug, Clone)]
pub struct SegmentLine {
    cone: Cone,
    dda: ConeDda<i64>,
    point: [i64; 3],
    remaining: [i64; 3],
    /// 2·Π n (the key of the end point), to report t in [0, 1].
    key_scale: f64,
    started: bool,
}

impl SegmentLine {
    pub fn new(kind: LatticeKind, p: [i64; 3], q: [i64; 3]) -> Result<Self, LatticeError> {
        let d = sub_i(q, p);
        let (cone, n) = if d == [0, 0, 0] {
            (decompose(kind, [1.0, 0.0, 0.0]).cone, [0, 0, 0])
        } else {
            decompose_integer(kind, d)
        };
        if let Some(&big) = n.iter().find(|&&c| c > MAX_SEGMENT_COEFF) {
            return Err(LatticeError::TooLong {
                steps: big as u64,
                max: MAX_SEGMENT_COEFF as u64,
            });
        }
        // Zero coefficients drop out of the product, so the others still compare correctly.
        let prod: i64 = n.iter().filter(|&&c| c > 0).product();
        let mut keys = [i64::MAX; 3];
        let mut incs = [0; 3];
        for x in 0..3 {
            if n[x] > 0 {
                keys[x] = prod / n[x];
                incs[x] = 2 * (prod / n[x]);
            }
        }
        Ok(SegmentLine {
            cone,
            dda: ConeDda { keys, incs },
            point: p,
            remaining: n,
            key_scale: 2.0 * prod as f64,
            started: false,
        })
    }

    pub fn cone(&self) -> Cone {
        self.cone
    }
}

impl Iterator for SegmentLine {
    type Item = TracePoint;

    fn next(&mut self) -> Option<TracePoint> {
        if !self.started {
            self.started = true;
            return Some(TracePoint {
                point: self.point,
                t: 0.0,
            });
        }
        if self.remaining == [0, 0, 0] {
            return None;
        }
        let (x, key) = self.dda.step();
        self.remaining[x] -= 1;
        if self.remaining[x] == 0 {
            // Done along X: its key must never win again.
            self.dda.keys[x] = i64::MAX;
            self.dda.incs[x] = 0;
        }
        let s = self.cone.steps[x];
        self.point = add_i(self.point, s);
        Some(TracePoint {
            point: self.point,
            t: key as f64 / self.key_scale,
        })
    }
}

/// Which tracer follows a ray through the lattice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tracer {
    /// The paper's discrete line: face-connected, cheap, approximates the ray.
    #[default]
    Line,
    /// The exact Voronoi cell walk: every cell the ray crosses.
    Walk,
}

/// The lattice points from the cell holding `from` to the cell holding `to` (lattice
/// units): the paper's line between those two lattice points, or the exact cell walk of
/// the real segment.
pub fn trace_segment(
    kind: LatticeKind,
    from: [f64; 3],
    to: [f64; 3],
    tracer: Tracer,
) -> Result<Vec<TracePoint>, LatticeError> {
    check_range(from)?;
    check_range(to)?;
    if from == to {
        return Err(LatticeError::ZeroLength(from));
    }
    match tracer {
        Tracer::Line => {
            Ok(SegmentLine::new(kind, nearest(kind, from), nearest(kind, to))?.collect())
        }
        Tracer::Walk => {
            let d = sub(to, from);
            Ok(super::CellWalk::new(kind, from, d, 0.0, 1.0)?.collect())
        }
    }
}
