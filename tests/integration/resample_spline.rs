//! The interpolating cubic B-spline of a cubic volume: it reproduces its samples, and away
//! from the border it reproduces cubic polynomials and their derivatives.

use latticeray::volume::bspline::BSpline;
use latticeray::volume::CubicVolume;

fn sample(dims: [usize; 3], spacing: [f64; 3], f: impl Fn([f64; 3]) -> f64) -> CubicVolume {
    let mut data = Vec::with_capacity(dims.iter().product());
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                data.push(f(world([i, j, k], spacing)) as f32);
            }
        }
    }
    CubicVolume::new(dims, spacing, data)
}

fn world(ijk: [usize; 3], spacing: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|a| ijk[a] as f64 * spacing[a])
}

/// A full cubic (every monomial of degree ≤ 3 with a non-zero coefficient somewhere).
fn cubic(w: [f64; 3]) -> f64 {
    let [x, y, z] = w;
    0.02 * x * x * x - 0.03 * x * x * y + 0.05 * x * y * z + 0.04 * y * y * y - 0.01 * z * z * z
        + 0.1 * y * z * z
        + 0.3 * x * x
        - 0.2 * z * z
        + 2.0 * x
        - y
        + 0.5 * z
        + 1.0
}

fn cubic_gradient(w: [f64; 3]) -> [f64; 3] {
    let [x, y, z] = w;
    [
        0.06 * x * x - 0.06 * x * y + 0.05 * y * z + 0.6 * x + 2.0,
        -0.03 * x * x + 0.05 * x * z + 0.12 * y * y + 0.1 * z * z - 1.0,
        0.05 * x * y - 0.03 * z * z + 0.2 * y * z - 0.4 * z + 0.5,
    ]
}

#[test]
fn reproduces_the_input_samples() {
    // An irregular volume (values in [0, 1000), like a CT's), anisotropic spacing.
    let dims = [23, 17, 12];
    let spacing = [0.8, 1.0, 1.5];
    let v = sample(dims, spacing, |w| {
        let h = (w[0] * 12.9898 + w[1] * 78.233 + w[2] * 37.719).sin() * 43758.5453;
        (h - h.floor()) * 1000.0
    });
    let s = BSpline::interpolate(&v).unwrap();
    let mut worst = 0.0f64;
    for k in 0..dims[2] {
        for j in 0..dims[1] {
            for i in 0..dims[0] {
                let value = s.value(world([i, j, k], spacing));
                worst = worst.max((value - v.at(i, j, k) as f64).abs() / 1000.0);
            }
        }
    }
    println!("spline at its samples: worst relative error {worst:.2e}");
    // f32 rounding of values up to 1000.
    assert!(worst <= 1e-6, "worst relative error {worst}");
}

/// Worst errors of value (relative to the volume's largest |value|) and gradient (relative
/// to the true gradient's length, at least 1) over a 7×7×7 pattern of off-grid points at
/// least `margin` samples from every face.
fn worst_cubic_errors(margin: f64) -> (f64, f64) {
    let dims = [32, 30, 28];
    let spacing = [1.0, 0.75, 1.25];
    let v = sample(dims, spacing, cubic);
    let s = BSpline::interpolate(&v).unwrap();
    let scale_v = v.data.iter().fold(0.0f32, |m, x| m.max(x.abs())) as f64;
    let mut worst_v = 0.0f64;
    let mut worst_g = 0.0f64;
    for a in 0..7 {
        for b in 0..7 {
            for c in 0..7 {
                let w = [a, b, c].map(|t| t as f64 / 6.0).map(|f| f * 0.93 + 0.031);
                let w = [0, 1, 2].map(|ax| {
                    let inner = (dims[ax] - 1) as f64 - 2.0 * margin;
                    (margin + w[ax] * inner) * spacing[ax]
                });
                let (value, g) = s.value_and_gradient(w);
                let g_true = cubic_gradient(w);
                let g_scale = g_true.iter().map(|x| x * x).sum::<f64>().sqrt().max(1.0);
                worst_v = worst_v.max((value - cubic(w)).abs() / scale_v);
                for ax in 0..3 {
                    worst_g = worst_g.max((g[ax] - g_true[ax]).abs() / g_scale);
                }
            }
        }
    }
    (worst_v, worst_g)
}

/// Mirroring bends a polynomial at the faces (its mirror image is not the same cubic), and
/// the spline's error from that decays as |z|^d = 0.268^d with the distance d in samples:
/// from about 10 samples in the spline is exact to f32 rounding.
#[test]
fn reproduces_cubic_polynomials_and_their_gradient_away_from_the_border() {
    let (value_3, gradient_3) = worst_cubic_errors(3.0);
    println!("cubic 3 samples in: value {value_3:.2e}, gradient {gradient_3:.2e}");
    assert!(
        value_3 <= 1e-4,
        "value 3 samples in: worst relative error {value_3}"
    );
    let (value_10, gradient_10) = worst_cubic_errors(10.0);
    println!("cubic 10 samples in: value {value_10:.2e}, gradient {gradient_10:.2e}");
    assert!(
        value_10 <= 1e-7,
        "value 10 samples in: worst relative error {value_10}"
    );
    assert!(
        gradient_10 <= 6e-6,
        "gradient 10 samples in: worst relative error {gradient_10}"
    );
}

#[test]
fn border_error_decays_geometrically() {
    // The same cubic along x only: error at distance d from the face shrinks with |z|^d.
    let n = 40;
    let v = sample([n, 1, 1], [1.0; 3], |w| cubic([w[0], 0.0, 0.0]));
    let s = BSpline::interpolate(&v).unwrap();
    let err = |d: f64| {
        let x = d + 0.5;
        (s.value([x, 0.0, 0.0]) - cubic([x, 0.0, 0.0])).abs()
    };
    let (e1, e4) = (err(1.0), err(4.0));
    assert!(
        e1 > 1e-3,
        "a cubic's mirror image is not a cubic: error {e1} near the face"
    );
    let ratio = e4 / e1;
    println!("border error: {e1:.2e} 1 sample in, {e4:.2e} 4 in, ratio {ratio:.4}");
    // 0.268³ ≈ 0.019.
    assert!(ratio < 0.05, "error ratio over 3 samples {ratio}");
}
