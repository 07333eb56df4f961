//! Cost of one evaluation (value and gradient) of each lattice-native reconstruction of
//! the Marschner–Lobb signal sampled at 41³-equivalent (density 1), at points spread over
//! the volume, and the time to solve each one's coefficients.
//! `cargo bench --bench reconstruction`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use latticeray::lattice::LatticeKind;
use latticeray::volume::reconstruction::{BoxFilter, BoxSpline, LatticeSpline, SolveOptions};
use latticeray::volume::synthetic::{sample_on_lattice, Shape, SyntheticSpec};
use latticeray::volume::{Cancel, LatticeVolume, ScalarField};

/// Points spread over [0, 40]³ (an additive recurrence, the same for every field).
fn points(count: usize) -> Vec<[f64; 3]> {
    let alpha = [
        0.819_172_513_396_164_4,
        0.671_043_606_703_789_2,
        0.549_700_477_901_970_8,
    ];
    (0..count)
        .map(|n| alpha.map(|a| 40.0 * (0.5 + a * n as f64).fract()))
        .collect()
}

fn evaluations(c: &mut Criterion, name: &str, field: &dyn ScalarField) {
    let pts = points(4096);
    c.bench_function(&format!("reconstruction/evaluate/{name}"), |b| {
        b.iter(|| {
            let mut sum = 0.0;
            for &p in &pts {
                let (v, g) = field.value_gradient(black_box(p));
                sum += v + g[0];
            }
            black_box(sum)
        })
    });
}

fn bench_reconstruction(c: &mut Criterion) {
    let spec = SyntheticSpec::new(
        [41; 3],
        Shape::MarschnerLobb {
            alpha: 0.25,
            fm: 6.0,
        },
    )
    .unwrap();
    let volume = |kind| -> LatticeVolume { sample_on_lattice(&spec, kind, 1.0).unwrap() };
    let (bcc, fcc) = (volume(LatticeKind::Bcc), volume(LatticeKind::Fcc));
    let render_solve = SolveOptions {
        tolerance: 1e-3,
        max_iterations: 4000,
    };
    for (name, v) in [("coset_bspline bcc", &bcc), ("coset_bspline fcc", &fcc)] {
        let s = LatticeSpline::interpolate_with(v, render_solve, Cancel::NEVER).unwrap();
        println!(
            "{name}: {} taps per evaluation, {:?}",
            s.taps_per_evaluation(),
            s.report()
        );
        evaluations(c, name, &s);
    }
    let mut group = c.benchmark_group("reconstruction/solve");
    group.sample_size(10);
    let mut splines = Vec::new();
    for filter in BoxFilter::ALL {
        let v = if filter.lattice() == LatticeKind::Bcc {
            &bcc
        } else {
            &fcc
        };
        let s = BoxSpline::interpolate(v, filter, SolveOptions::default()).unwrap();
        println!(
            "{filter:?}: {} shifts per evaluation at most, {:?}",
            s.taps_per_evaluation(),
            s.report()
        );
        group.bench_function(format!("{filter:?}"), |b| {
            b.iter(|| BoxSpline::interpolate(v, filter, SolveOptions::default()).unwrap())
        });
        splines.push((filter, s));
    }
    group.finish();
    for (filter, s) in &splines {
        evaluations(c, &format!("{filter:?}"), s);
    }
}

criterion_group!(benches, bench_reconstruction);
criterion_main!(benches);
