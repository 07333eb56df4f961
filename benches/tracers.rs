//! Tracer steps per second, per lattice and tracer, on one core.
//! `cargo bench --bench tracers`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use latticeray::geometry::normalize;
use latticeray::lattice::{CellWalk, DiscreteLine, LatticeKind, SegmentLine};

/// Deterministic rays: origins in a 64³ box, random directions, 256 lattice units long.
fn rays(n: usize) -> Vec<([f64; 3], [f64; 3])> {
    let mut s = 0x853c49e6748fea9bu64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let o = [next() * 64.0, next() * 64.0, next() * 64.0];
            let d = [next() - 0.5, next() - 0.5, next() - 0.5];
            (o, d)
        })
        .collect()
}

const LENGTH: f64 = 256.0;

fn count_steps<I: Iterator<Item = latticeray::lattice::TracePoint>>(it: I) -> u64 {
    // Sum the coordinates so the optimiser cannot drop the walk.
    let mut sum = 0i64;
    let mut n = 0u64;
    for p in it {
        sum = sum.wrapping_add(p.point[0] ^ p.point[1] ^ p.point[2]);
        n += 1;
    }
    black_box(sum);
    n - 1
}

fn bench_tracers(c: &mut Criterion) {
    let rays = rays(256);
    for kind in LatticeKind::ALL {
        let unit = |d: [f64; 3]| normalize(d).expect("a random direction is not zero");
        let line_steps: u64 = rays
            .iter()
            .map(|(o, d)| count_steps(DiscreteLine::new(kind, *o, unit(*d), 0.0, LENGTH).unwrap()))
            .sum();
        let walk_steps: u64 = rays
            .iter()
            .map(|(o, d)| count_steps(CellWalk::new(kind, *o, unit(*d), 0.0, LENGTH).unwrap()))
            .sum();
        let mut g = c.benchmark_group(format!("tracer/{kind}"));
        g.throughput(Throughput::Elements(line_steps));
        g.bench_function("line", |b| {
            b.iter(|| {
                rays.iter()
                    .map(|(o, d)| {
                        count_steps(DiscreteLine::new(kind, *o, unit(*d), 0.0, LENGTH).unwrap())
                    })
                    .sum::<u64>()
            })
        });
        g.throughput(Throughput::Elements(walk_steps));
        g.bench_function("walk", |b| {
            b.iter(|| {
                rays.iter()
                    .map(|(o, d)| {
                        count_steps(CellWalk::new(kind, *o, unit(*d), 0.0, LENGTH).unwrap())
                    })
                    .sum::<u64>()
            })
        });
        let segments: Vec<([i64; 3], [i64; 3])> = rays
            .iter()
            .map(|(o, d)| {
                let p = latticeray::lattice::nearest(kind, *o);
                let e = unit(*d);
                let q = latticeray::lattice::nearest(kind, [0, 1, 2].map(|a| o[a] + LENGTH * e[a]));
                (p, q)
            })
            .collect();
        let seg_steps: u64 = segments
            .iter()
            .map(|(p, q)| count_steps(SegmentLine::new(kind, *p, *q).unwrap()))
            .sum();
        g.throughput(Throughput::Elements(seg_steps));
        g.bench_function("segment", |b| {
            b.iter(|| {
                segments
                    .iter()
                    .map(|(p, q)| count_steps(SegmentLine::new(kind, *p, *q).unwrap()))
                    .sum::<u64>()
            })
        });
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(2)).sample_size(20);
    targets = bench_tracers
}
criterion_main!(benches);
