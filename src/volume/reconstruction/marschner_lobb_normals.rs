//! Accuracy check of the lattice spline on the Marschner–Lobb signal sampled at
//! 41³-equivalent (density 1) on each lattice: the angle between the spline's gradient
//! and the analytic gradient at points of the analytic iso-surface 0.5, found by the
//! analytic field's own ray test along random rays (the truth, which only a test reads).

use super::test_support::Rng;
use super::LatticeSpline;
use crate::lattice::LatticeKind;
use crate::volume::synthetic::{sample_on_lattice, AnalyticField, Shape, SyntheticSpec};

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|c| c / n)
}

/// Mean and 95th percentile of the angle (degrees) between −∇f of the spline and the
/// analytic outward normal at `count` iso-surface points.
fn angle_errors(spline: &LatticeSpline, field: &dyn AnalyticField, count: usize) -> (f64, f64) {
    let m = field.world_max();
    let mut rng = Rng(16);
    let mut angles = Vec::with_capacity(count);
    while angles.len() < count {
        let origin = m.map(|w| rng.uniform(0.0, w));
        if field.value(origin) >= field.iso() {
            continue;
        }
        let z = rng.uniform(-1.0, 1.0);
        let phi = rng.uniform(0.0, std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        let dir = [r * phi.cos(), r * phi.sin(), z];
        let Some(hit) = field.intersect(origin, dir, 0.0, f64::INFINITY) else {
            continue;
        };
        let (_, g) = spline.value_and_gradient(hit.point);
        let n = unit(g.map(|c| -c));
        let cos = n.iter().zip(&hit.normal).map(|(a, b)| a * b).sum::<f64>();
        angles.push(cos.clamp(-1.0, 1.0).acos().to_degrees());
    }
    angles.sort_by(f64::total_cmp);
    let mean = angles.iter().sum::<f64>() / count as f64;
    (mean, angles[count * 95 / 100])
}

#[test]
fn marschner_lobb_gradient_directions_on_the_iso_surface() {
    let spec = SyntheticSpec::new(
        [41; 3],
        Shape::MarschnerLobb {
            alpha: 0.25,
            fm: 6.0,
        },
    )
    .unwrap();
    let field = spec.field();
    let mut means = Vec::new();
    // Measured mean angles: 11.2° (CC), 2.33° (BCC), 3.13° (FCC).
    for (kind, bound) in [
        (LatticeKind::Cc, 14.0),
        (LatticeKind::Bcc, 3.0),
        (LatticeKind::Fcc, 4.0),
    ] {
        let volume = sample_on_lattice(&spec, kind, 1.0).unwrap();
        let start = std::time::Instant::now();
        let spline = LatticeSpline::interpolate(&volume).unwrap();
        let ms = start.elapsed().as_secs_f64() * 1e3;
        let (mean, p95) = angle_errors(&spline, field.as_ref(), 4000);
        let r = spline.report();
        println!(
            "marschner-lobb 41³-equivalent {kind}: {} samples, {} CG iterations (relative \
             residual {:.1e}), build {ms:.0} ms; gradient angle mean {mean:.2}°, p95 {p95:.2}°",
            volume.grid.layout().len(),
            r.iterations,
            r.relative_residual,
        );
        assert!(r.converged, "{kind}: {r:?}");
        assert!(mean <= bound, "{kind}: mean {mean}°");
        means.push(mean);
    }
    // BCC and FCC ahead of CC at (about) equal sample counts: measured 0.21× and 0.28×.
    assert!(
        means[1] <= 0.3 * means[0] && means[2] <= 0.4 * means[0],
        "{means:?}"
    );
}
