//! Building the smooth surface for the paper's case: a 100³ CT-like volume (the synthetic
//! phantom) resampled onto BCC at density 2, with both estimators.
//! `cargo bench --bench surface`

use criterion::{criterion_group, criterion_main, Criterion};
use latticeray::lattice::LatticeKind;
use latticeray::surface::{EstimatorSource, MomentOperator, Surface, SurfaceParams};
use latticeray::volume::bspline::BSpline;
use latticeray::volume::resample::resample;
use latticeray::volume::synthetic::{sample_on_cubic, Shape, SyntheticSpec};

fn bench_surface(c: &mut Criterion) {
    let spec = SyntheticSpec::new([100; 3], Shape::Phantom).unwrap();
    let cubic = sample_on_cubic(&spec);
    let spline = BSpline::interpolate(&cubic).unwrap();
    let lattice_volume = resample(&cubic, LatticeKind::Bcc, 2.0, false)
        .unwrap()
        .volume;
    let params = SurfaceParams {
        iso: spec.iso(),
        offset: 0.0,
        world_max: cubic.world_max(),
    };
    let op = MomentOperator::for_lattice(&lattice_volume.lattice);
    for (name, source) in [
        ("gradient", EstimatorSource::Gradient(&spline)),
        ("moments", EstimatorSource::Moments(&op)),
    ] {
        let s = Surface::build(&lattice_volume, &source, &params).unwrap();
        let (band_bytes, class_bytes) = s.bytes();
        println!(
            "surface/{name}: {} samples, {} band cells, band {:.1} MiB ({:.1} B/cell), classification {:.1} MiB, {} fallback cells",
            lattice_volume.grid.layout().len(),
            s.band().len(),
            band_bytes as f64 / 1048576.0,
            band_bytes as f64 / s.band().len() as f64,
            class_bytes as f64 / 1048576.0,
            s.fallback_cells().unwrap_or(0)
        );
        c.bench_function(&format!("surface/100³→bcc ρ2/{name}"), |b| {
            b.iter(|| Surface::build(&lattice_volume, &source, &params).unwrap())
        });
    }
    c.bench_function("surface/moment operator tables", |b| {
        b.iter(|| MomentOperator::for_lattice(&lattice_volume.lattice))
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3)).sample_size(10);
    targets = bench_surface
}
criterion_main!(benches);
