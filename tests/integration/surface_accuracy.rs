//! Accuracy of the smooth surface's coefficients and normals against analytic truth, for
//! both estimators, on planes, the sphere and the torus. The bounds are regression bounds,
//! about 1.5–3× the figures each test prints; those at the int8 step (a/254) are its
//! theoretical limit.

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
        // Away from the box border, whose faces also bound the coefficients there.
        if (0..3).any(|i| x[i] < 4.0 * a || x[i] > world_max[i] - 4.0 * a) {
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

fn build(
    volume: &LatticeVolume,
    field: &dyn ScalarField,
    moments: bool,
    world_max: [f64; 3],
    offset: f64,
) -> Surface {
    let params = SurfaceParams {
        iso: 0.5,
        offset,
        world_max,
    };
    if moments {
        let op = MomentOperator::for_lattice(&volume.lattice);
        Surface::build(volume, &EstimatorSource::Moments(&op), &params).unwrap()
    } else {
        Surface::build(volume, &EstimatorSource::Gradient(field), &params).unwrap()
    }
}

fn sphere_surface(kind: LatticeKind, moments: bool, offset: f64) -> Surface {
    let spec = SyntheticSpec::new(
        [64; 3],
        Shape::Sphere {
            radius: 20.0,
            center: [31.5; 3],
        },
    )
    .unwrap();
    let volume = sample_on_lattice(&spec, kind, 1.0).unwrap();
    let field = spec.field();
    let f = AnalyticScalarField(field.as_ref());
    build(&volume, &f, moments, spec.world_max(), offset)
}

fn sphere_truth(radius: f64) -> impl Fn([f64; 3]) -> (f64, [f64; 3]) {
    move |x| {
        let v = [x[0] - 31.5, x[1] - 31.5, x[2] - 31.5];
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        (radius - r, v.map(|c| c / r))
    }
}

fn sphere_errors(kind: LatticeKind, moments: bool) -> Errors {
    errors(
        &sphere_surface(kind, moments, 0.0),
        sphere_truth(20.0),
        [63.0; 3],
    )
}

#[test]
fn sphere_gradient_estimator_meets_its_goal_on_bcc() {
    let e = sphere_errors(LatticeKind::Bcc, false);
    println!("sphere r=20, 64³, BCC ρ=1, gradient: {e:?}");
    assert!(e.cells > 5000);
    // The estimate is exact up to the int8 step: its error is the quantisation, ≤ a/254.
    assert!(e.dist_max <= 0.5 / 127.0 + 1e-9, "{e:?}");
    assert!(e.normal_mean <= 0.12, "{e:?}");
    assert!(e.dist_p95 <= 0.006, "{e:?}");
    assert!(e.normal_p95 <= 0.3, "{e:?}");
}

#[test]
fn sphere_moment_estimator_meets_its_goal_on_bcc_and_fcc() {
    for kind in [LatticeKind::Bcc, LatticeKind::Fcc] {
        let e = sphere_errors(kind, true);
        println!("sphere r=20, 64³, {kind} ρ=1, moments: {e:?}");
        assert!(e.dist_p95 <= 0.015, "{kind} {e:?}");
        // The mean is what the curvature correction leaves of the bias of a curved edge.
        assert!(e.dist_mean <= 0.006, "{kind} {e:?}");
        assert!(e.normal_p95 <= 0.3, "{kind} {e:?}");
    }
}

/// The mean signed distance error of the moment estimator's band cells on spheres of three
/// radii (cube sides, positive where the estimate lies outside the truth): a curved edge
/// biases the step operator by about a quarter of κ·R², in proportion to 1/radius, and the
/// curvature correction must remove it at every radius.
#[test]
fn moment_estimator_has_no_curvature_bias() {
    for kind in [LatticeKind::Bcc, LatticeKind::Fcc] {
        for radius in [10.0, 20.0, 28.0] {
            let spec = SyntheticSpec::new(
                [64; 3],
                Shape::Sphere {
                    radius,
                    center: [31.5; 3],
                },
            )
            .unwrap();
            let volume = sample_on_lattice(&spec, kind, 1.0).unwrap();
            let field = spec.field();
            let f = AnalyticScalarField(field.as_ref());
            let s = build(&volume, &f, true, spec.world_max(), 0.0);
            let a = s.lattice().spacing();
            let truth = sphere_truth(radius);
            let signed: Vec<f64> = s
                .band()
                .points()
                .filter_map(|p| {
                    let x = s.lattice().point_to_world(p);
                    let inner = (0..3).all(|i| x[i] >= 4.0 * a && x[i] <= 63.0 - 4.0 * a);
                    inner.then(|| (s.distance(p).unwrap() - truth(x).0) / a)
                })
                .collect();
            let mean = signed.iter().sum::<f64>() / signed.len() as f64;
            println!("sphere r={radius}, 64³, {kind} ρ=1, moments: mean signed error {mean:.5}");
            assert!(signed.len() > 1000, "{kind} r {radius}");
            assert!(mean.abs() <= 0.0018, "{kind} r {radius}: {mean}");
        }
    }
}

/// A planar tanh edge v = ½ + ½·tanh(n·x − c) (width 1, like the synthetic volumes).
struct Plane {
    n: [f64; 3],
    c: f64,
}

impl ScalarField for Plane {
    fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        let s = self.n[0] * x[0] + self.n[1] * x[1] + self.n[2] * x[2] - self.c;
        let t = s.tanh();
        (0.5 + 0.5 * t, self.n.map(|c| 0.5 * (1.0 - t * t) * c))
    }
}

fn plane_errors(kind: LatticeKind, moments: bool) -> Errors {
    let world_max = [24.0; 3];
    let placement = place_with_density(kind, 1.0, [1.0; 3], world_max).unwrap();
    let (mut dist, mut normal) = (Vec::new(), Vec::new());
    let mut cells = 0;
    // 12 orientations × 5 sub-voxel offsets.
    for i in 0..12 {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / 12.0;
        let phi = 2.399963 * i as f64;
        let r = (1.0 - z * z).sqrt();
        let n = [r * phi.cos(), r * phi.sin(), z];
        for j in 0..5 {
            let c = n.iter().sum::<f64>() * 12.0 + j as f64 * 0.2;
            let plane = Plane { n, c };
            let lattice = placement.lattice;
            let grid = LatticeGrid::from_fn(placement.layout.clone(), |p| {
                plane.value(lattice.point_to_world(p)) as f32
            });
            let volume = LatticeVolume { lattice, grid };
            let s = build(&volume, &plane, moments, world_max, 0.0);
            let e = errors(
                &s,
                |x| (n[0] * x[0] + n[1] * x[1] + n[2] * x[2] - c, n.map(|v| -v)),
                world_max,
            );
            dist.push(e.dist_p95);
            normal.push(e.normal_p95);
            cells += e.cells;
        }
    }
    let max = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    Errors {
        dist_mean: dist.iter().sum::<f64>() / dist.len() as f64,
        dist_p95: max(&dist),
        dist_max: max(&dist),
        normal_mean: normal.iter().sum::<f64>() / normal.len() as f64,
        normal_p95: max(&normal),
        cells,
    }
}

#[test]
fn planes_at_many_offsets_and_orientations() {
    // Figures: the worst p95 over 60 planes, in cube sides and degrees.
    for kind in LatticeKind::ALL {
        let g = plane_errors(kind, false);
        let m = plane_errors(kind, true);
        println!("planes {kind}: gradient {g:?}\nplanes {kind}: moments {m:?}");
        // CC's band is two cells thin, so its quadratic models are the noisiest.
        let (gn, md, mn) = match kind {
            LatticeKind::Cc => (0.35, 0.06, 2.0),
            LatticeKind::Bcc => (0.35, 0.02, 0.4),
            LatticeKind::Fcc => (0.2, 0.02, 0.25),
        };
        assert!(
            g.dist_p95 <= 0.0045 && g.normal_p95 <= gn,
            "{kind} gradient {g:?}"
        );
        assert!(
            m.dist_p95 <= md && m.normal_p95 <= mn,
            "{kind} moments {m:?}"
        );
    }
}

#[test]
fn torus_accuracy() {
    let spec = SyntheticSpec::new(
        [64; 3],
        Shape::Torus {
            major_radius: 18.0,
            minor_radius: 8.0,
            center: [31.5; 3],
        },
    )
    .unwrap();
    for kind in LatticeKind::ALL {
        let volume = sample_on_lattice(&spec, kind, 1.0).unwrap();
        let field = spec.field();
        let truth = |x: [f64; 3]| {
            let v = [x[0] - 31.5, x[1] - 31.5, x[2] - 31.5];
            let rho = (v[0] * v[0] + v[1] * v[1]).sqrt();
            let ring = [v[0] * 18.0 / rho, v[1] * 18.0 / rho, 0.0];
            let w = [v[0] - ring[0], v[1] - ring[1], v[2]];
            let d = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
            (8.0 - d, w.map(|c| c / d))
        };
        for moments in [false, true] {
            let s = build(
                &volume,
                &AnalyticScalarField(field.as_ref()),
                moments,
                spec.world_max(),
                0.0,
            );
            let e = errors(&s, truth, spec.world_max());
            println!("torus R=18 r=8, 64³, {kind} ρ=1, moments={moments}: {e:?}");
            // The tube's radius is only 6.3 cube sides on BCC.
            let (d, n) = match (moments, kind) {
                (false, LatticeKind::Bcc) => (0.0045, 0.4),
                (false, _) => (0.0045, 0.8),
                (true, LatticeKind::Cc) => (0.06, 2.5),
                (true, LatticeKind::Bcc) => (0.02, 0.8),
                (true, LatticeKind::Fcc) => (0.015, 1.2),
            };
            assert!(
                e.dist_p95 <= d && e.normal_p95 <= n,
                "{kind} {moments} {e:?}"
            );
        }
    }
}

#[test]
fn quantisation_error_is_at_most_half_a_step() {
    use latticeray::surface::{dequantize, quantize};
    for i in -20000..=20000 {
        let d = i as f64 / 20000.0;
        assert!(
            (dequantize(quantize(d)) - d).abs() <= 0.5 / 127.0 + 1e-12,
            "{d}"
        );
    }
    assert_eq!(quantize(5.0), 127);
    assert_eq!(quantize(-5.0), -128);
    assert_eq!(quantize(f64::NAN), 0);
}

#[test]
fn a_small_offset_moves_only_coefficients() {
    let base = sphere_surface(LatticeKind::Bcc, false, 0.0);
    let moved = sphere_surface(LatticeKind::Bcc, false, 0.3);
    assert!(!moved.reclassified);
    let before: Vec<_> = base.band().points().collect();
    let after: Vec<_> = moved.band().points().collect();
    assert_eq!(before, after);
    let e = errors(&moved, sphere_truth(20.3), [63.0; 3]);
    println!("sphere r=20 offset 0.3, BCC ρ=1, gradient: {e:?}");
    assert!(e.dist_p95 <= 0.005, "{e:?}");
}

#[test]
fn a_large_offset_reclassifies() {
    for offset in [2.5, -3.0] {
        let moved = sphere_surface(LatticeKind::Bcc, false, offset);
        assert!(moved.reclassified);
        let e = errors(&moved, sphere_truth(20.0 + offset), [63.0; 3]);
        println!("sphere r=20 offset {offset}, BCC ρ=1, gradient: {e:?}");
        assert!(
            e.dist_p95 <= 0.0045 && e.normal_p95 <= 0.25,
            "{offset}: {e:?}"
        );
    }
}
