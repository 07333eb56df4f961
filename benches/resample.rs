//! Resampling speed: the paper's case (a 100³ CT onto BCC at density 2, prefilter
//! included) with and without gradient, and 256³ onto BCC at density 1. Before timing,
//! prints the sample counts and the peak heap bytes each resampling reports.

use criterion::{criterion_group, criterion_main, Criterion};
use latticeray::lattice::LatticeKind;
use latticeray::volume::bspline::BSpline;
use latticeray::volume::resample::resample;
use latticeray::volume::CubicVolume;

/// A CT-like volume: smooth structures plus a hashed noise of ±5 % (so the data are not
/// trivially compressible for the filter), values in about [0, 1000].
fn ct_like(n: usize) -> CubicVolume {
    let mut data = Vec::with_capacity(n * n * n);
    let c = (n - 1) as f64 / 2.0;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let (x, y, z) = (i as f64 - c, j as f64 - c, k as f64 - c);
                let r = (x * x + y * y + 0.6 * z * z).sqrt() / c;
                let bone = if r < 0.4 {
                    800.0
                } else if r < 0.8 {
                    300.0
                } else {
                    20.0
                };
                let h = ((i * 73856093) ^ (j * 19349663) ^ (k * 83492791)) % 1000;
                data.push((bone + (h as f64 - 500.0) * 0.1) as f32);
            }
        }
    }
    CubicVolume::new([n; 3], [1.0; 3], data)
}

fn report(name: &str, v: &CubicVolume, kind: LatticeKind, density: f64, gradient: bool) {
    match resample(v, kind, density, gradient) {
        Ok(r) => {
            let mib = |b: usize| b as f64 / (1024.0 * 1024.0);
            let coefficients = v.len() * std::mem::size_of::<f32>();
            let output = r.volume.grid.bytes() + r.gradient.as_ref().map_or(0, |g| g.bytes());
            println!(
                "{name}: {} samples, coefficients {:.1} MiB, output {:.1} MiB, peak {:.1} MiB",
                r.volume.grid.data().len(),
                mib(coefficients),
                mib(output),
                mib(r.peak_bytes)
            );
        }
        Err(e) => println!("{name}: {e}"),
    }
}

fn benches(c: &mut Criterion) {
    let ct = ct_like(100);
    let big = ct_like(256);
    report("100³ → BCC ρ 2", &ct, LatticeKind::Bcc, 2.0, false);
    report(
        "100³ → BCC ρ 2 + gradient",
        &ct,
        LatticeKind::Bcc,
        2.0,
        true,
    );
    report("256³ → BCC ρ 1", &big, LatticeKind::Bcc, 1.0, false);
    report(
        "256³ → BCC ρ 1 + gradient",
        &big,
        LatticeKind::Bcc,
        1.0,
        true,
    );

    let mut group = c.benchmark_group("resample");
    group.sample_size(20);
    group.bench_function("prefilter 100³", |b| b.iter(|| BSpline::interpolate(&ct)));
    group.bench_function("100³ → bcc ρ2", |b| {
        b.iter(|| resample(&ct, LatticeKind::Bcc, 2.0, false))
    });
    group.bench_function("100³ → bcc ρ2 + gradient", |b| {
        b.iter(|| resample(&ct, LatticeKind::Bcc, 2.0, true))
    });
    group.sample_size(10);
    group.bench_function("256³ → bcc ρ1", |b| {
        b.iter(|| resample(&big, LatticeKind::Bcc, 1.0, false))
    });
    group.bench_function("256³ → bcc ρ1 + gradient", |b| {
        b.iter(|| resample(&big, LatticeKind::Bcc, 1.0, true))
    });
    group.finish();
}

criterion_group!(resample_benches, benches);
criterion_main!(resample_benches);
