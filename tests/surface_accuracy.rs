//! Accuracy of the smooth surface's coefficients and normals against analytic truth, for
//! both estimators, on planes, the sphere and the torus.

use latticeray::lattice::{LatticeGrid, LatticeKind};
use latticeray::surface::{EstimatorSource, MomentOperator, Surface, SurfaceParams};
use latticeray::volume::placement::place_with_density;
use latticeray::volume::synthetic::{sample_on_lattice, Shape, SyntheticSpec};
use latticeray::volume::{AnalyticScalarField, LatticeVolume, ScalarField};

/// Error figures over the band cells, distances in cube sides, normals in degrees.
#[derive(Debug)]
struct Errors {
    dist_mean: f64,
    dist_p95: f64,
    dist_max: f64,
    normal_mean: f64,
    normal_p95: f64,
    cells: usize,
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    d.clamp(-1.0, 1.0).acos().to_degrees()
}

/// Compares every band cell (inside the box, away from its border) with the exact signed
/// distance and normal.
fn errors(
    surface: &Surface,
    truth: impl Fn([f64; 3]) -> (f64, [f64; 3]),
    world_max: [f64; 3],
) -> Errors {
    let a = surface.lattice().spacing();
    let (mut dist, mut normal) = (Vec::new(), Vec::new());
    for p in surface.band().points() {
        let x = surface.lattice().point_to_world(p);
        if (0..3).any(|i| x[i] < 2.0 * a || x[i] > world_max[i] - 2.0 * a) {
            continue;
        }
        let (d, n) = truth(x);
        dist.push((surface.distance(p).unwrap() - d).abs() / a);
        if let Some(m) = surface.normal(p) {
            normal.push(angle_deg(m, n));
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    Errors {
        dist_mean: mean(&dist),
        dist_max: dist.iter().cloned().fold(0.0, f64::max),
        dist_p95: percentile(&mut dist, 0.95),
        normal_mean: mean(&normal),
        normal_p95: percentile(&mut normal, 0.95),
        cells: dist.len(),
    }
}

fn build(volume: &LatticeVolume, field: &dyn ScalarField, moments: bool, world_max: [f64; 3]) -> Surface {
    let params = SurfaceParams { iso: 0.5, offset: 0.0, world_max };
    if moments {
        let op = MomentOperator::for_lattice(&volume.lattice);
        Surface::build(volume, &EstimatorSource::Moments(&op), &params).unwrap()
    } else {
        Surface::build(volume, &EstimatorSource::Gradient(field), &params).unwrap()
    }
}

fn sphere_errors(kind: LatticeKind, moments: bool) -> Errors {
    let spec = SyntheticSpec::new(
        [64; 3],
        Shape::Sphere { radius: 20.0, center: [31.5; 3] },
    )
    .unwrap();
    let volume = sample_on_lattice(&spec, kind, 1.0).unwrap();
    let field = spec.field();
    let s = build(&volume, &AnalyticScalarField(field.as_ref()), moments, spec.world_max());
    errors(
        &s,
        |x| {
            let v = [x[0] - 31.5, x[1] - 31.5, x[2] - 31.5];
            let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            (20.0 - r, v.map(|c| c / r))
        },
        spec.world_max(),
    )
}

#[test]
fn sphere_gradient_estimator_meets_its_goal_on_bcc() {
    let e = sphere_errors(LatticeKind::Bcc, false);
    println!("sphere r=20, 64³, BCC ρ=1, gradient: {e:?}");
    assert!(e.cells > 5000);
    assert!(e.dist_p95 <= 0.03, "{e:?}");
    assert!(e.normal_p95 <= 0.5, "{e:?}");
}

#[test]
fn sphere_moment_estimator_meets_its_goal_on_bcc() {
    let e = sphere_errors(LatticeKind::Bcc, true);
    println!("sphere r=20, 64³, BCC ρ=1, moments: {e:?}");
    assert!(e.dist_p95 <= 0.08, "{e:?}");
    assert!(e.normal_p95 <= 2.0, "{e:?}");
}
