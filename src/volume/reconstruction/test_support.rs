//! Helpers of the reconstruction tests: a seeded generator and small lattice volumes.

use crate::lattice::{Lattice, LatticeGrid, LatticeKind, LatticeLayout};
use crate::volume::LatticeVolume;

/// splitmix64: deterministic numbers for the tests.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `f` (of the world position) at every point of the `kind` lattice of cube side `a` and
/// origin `origin`, in the lattice box [lo, hi].
pub fn volume(
    kind: LatticeKind,
    a: f64,
    origin: [f64; 3],
    lo: [i64; 3],
    hi: [i64; 3],
    f: impl Fn([f64; 3]) -> f64 + Sync,
) -> LatticeVolume {
    let lattice = Lattice::new(kind, a, origin).unwrap();
    let layout = LatticeLayout::new(kind, lo, hi).unwrap();
    let grid = LatticeGrid::from_fn(layout, |p| f(lattice.point_to_world(p)) as f32);
    LatticeVolume { lattice, grid }
}

/// A box of `cubes` cube sides per axis (lattice units: cubes × stride), cube side 1.1,
/// origin off 0 so world and lattice coordinates differ.
pub fn box_volume(
    kind: LatticeKind,
    cubes: i64,
    f: impl Fn([f64; 3]) -> f64 + Sync,
) -> LatticeVolume {
    let hi = cubes * kind.coset_stride();
    volume(kind, 1.1, [0.2, -0.3, 0.1], [0; 3], [hi; 3], f)
}

/// A uniformly random world point at least `margin` cube sides inside the volume's box.
pub fn point_inside(rng: &mut Rng, v: &LatticeVolume, margin: f64) -> [f64; 3] {
    let lo = v.lattice.point_to_world(v.grid.layout().lo());
    let hi = v.lattice.point_to_world(v.grid.layout().hi());
    let m = margin * v.lattice.spacing();
    [0, 1, 2].map(|a| rng.uniform(lo[a] + m, hi[a] - m))
}

/// Distance from world point `w` to the nearest face of the volume's box, in cube sides.
pub fn depth_in_box(v: &LatticeVolume, w: [f64; 3]) -> f64 {
    let lo = v.lattice.point_to_world(v.grid.layout().lo());
    let hi = v.lattice.point_to_world(v.grid.layout().hi());
    (0..3).fold(f64::INFINITY, |d, a| d.min(w[a] - lo[a]).min(hi[a] - w[a])) / v.lattice.spacing()
}

/// The largest |gradient − central difference (step `h`)| of a reconstruction over 2000
/// seeded points up to a cube side outside the volume's box, checking on the way that
/// `value_and_gradient` gives `value`'s value. With `skip_kinks`, an axis where the
/// central difference disagrees with the forward one (a gradient that jumps between the
/// two points, as a piecewise-linear spline's does) is left out.
pub fn worst_gradient_error(
    v: &LatticeVolume,
    value: impl Fn([f64; 3]) -> f64,
    value_and_gradient: impl Fn([f64; 3]) -> (f64, [f64; 3]),
    h: f64,
    skip_kinks: bool,
) -> f64 {
    let mut rng = Rng(5);
    let mut worst = 0.0f64;
    for _ in 0..2000 {
        let w = point_inside(&mut rng, v, -1.0);
        let (at, g) = value_and_gradient(w);
        assert_eq!(at, value(w));
        for a in 0..3 {
            let (mut p, mut m) = (w, w);
            p[a] += h;
            m[a] -= h;
            let fd = (value(p) - value(m)) / (2.0 * h);
            if skip_kinks && (fd - (value(p) - at) / h).abs() > 1e-6 {
                continue;
            }
            worst = worst.max((g[a] - fd).abs());
        }
    }
    worst
}
