//! Tests of the box splines: the tables against their definition, and the interpolants.

use super::filter::BoxFilter;
use super::stencil::Stencil;
use super::BoxSpline;
use crate::lattice::LatticeGrid;
use crate::volume::reconstruction::test_support::{
    box_volume, depth_in_box, point_inside, volume, worst_gradient_error, Rng,
};
use crate::volume::reconstruction::SolveOptions;
use crate::volume::LatticeVolume;

/// A box of `cubes` cube sides on the filter's lattice.
fn spline_volume(
    filter: BoxFilter,
    cubes: i64,
    f: impl Fn([f64; 3]) -> f64 + Sync,
) -> LatticeVolume {
    box_volume(filter.lattice(), cubes, f)
}

fn solve(v: &LatticeVolume, filter: BoxFilter) -> BoxSpline {
    solve_to(v, filter, SolveOptions::default().tolerance)
}

fn solve_to(v: &LatticeVolume, filter: BoxFilter, tolerance: f64) -> BoxSpline {
    let options = SolveOptions {
        tolerance,
        ..SolveOptions::default()
    };
    let s = BoxSpline::interpolate(v, filter, options).unwrap();
    assert!(s.report().converged, "{filter:?}: {:?}", s.report());
    s
}

#[test]
fn shifts_sum_to_one_with_zero_gradient() {
    for filter in BoxFilter::ALL {
        let start = std::time::Instant::now();
        let table = filter.table().as_ref().unwrap();
        let stencil = Stencil::new(table, filter.lattice());
        println!(
            "{filter:?}: {} pieces of degree {}, fit residual {:.1e}, built in {:.0} ms; \
             {} shifts per evaluation at most, {} prefilter taps",
            table.pieces.len(),
            table.degree,
            table.fit_residual,
            start.elapsed().as_secs_f64() * 1e3,
            stencil.max_entries,
            stencil.taps.len(),
        );
        assert_eq!(table.degree, filter.degree());
        let mut rng = Rng(1);
        let mut worst = 0.0f64;
        for _ in 0..4000 {
            let u = [0; 3].map(|_: i32| rng.uniform(-5.0, 5.0));
            let (_, r, entries, _) = stencil.locate(u);
            let (mut v, mut g) = (0.0, [0.0; 3]);
            for e in entries {
                let z = [0, 1, 2].map(|a| r[a] - e.offset_f[a]);
                let (pv, pg) = table.pieces[e.piece as usize].value_gradient(z, &table.exps);
                v += pv;
                (0..3).for_each(|a| g[a] += pg[a]);
            }
            worst = worst.max((v - 1.0).abs());
            worst = g.iter().fold(worst, |m, d| m.max(d.abs()));
        }
        println!("{filter:?}: max |Σ shifts − 1|, |∇ Σ shifts| {worst:.1e}");
        // Measured 1.1e-15 (linear), 4.7e-14 (quintic): the pieces are exact to rounding.
        assert!(worst < 1.5e-13, "{filter:?}: {worst}");
    }
}

#[test]
fn the_linear_bcc_box_spline_interpolates_as_it_is() {
    let table = BoxFilter::BccLinear.table().as_ref().unwrap();
    let stencil = Stencil::new(table, BoxFilter::BccLinear.lattice());
    assert_eq!(stencil.taps.len(), 1, "{:?}", stencil.taps);
    assert!((stencil.taps[0].1 - 1.0).abs() < 1e-14);
    // The others need a prefilter: their values at the neighbours are not 0.
    for filter in [BoxFilter::BccQuintic, BoxFilter::FccSix] {
        let s = Stencil::new(filter.table().as_ref().unwrap(), filter.lattice());
        assert!(s.taps.len() > 1, "{filter:?}");
        let sum: f64 = s.taps.iter().map(|t| t.1).sum();
        assert!((sum - 1.0).abs() < 1e-12, "{filter:?}: {sum}");
    }
}

#[test]
fn interpolates_random_samples() {
    for filter in BoxFilter::ALL {
        // Odd and even extents and a box off the origin: cosets of unequal dims.
        let shape = volume(
            filter.lattice(),
            0.9,
            [1.0, 0.5, -2.0],
            [-3, 2, 1],
            [9, 15, 12],
            |_| 0.0,
        );
        let mut rng = Rng(filter as u64 + 11);
        let data: Vec<f32> = (0..shape.grid.layout().len())
            .map(|_| rng.uniform(-1.0, 1.0) as f32)
            .collect();
        let grid = LatticeGrid::from_vec(shape.grid.layout().clone(), data).unwrap();
        let v = LatticeVolume {
            lattice: shape.lattice,
            grid,
        };
        let s = solve(&v, filter);
        let layout = v.grid.layout();
        let worst = (0..layout.len()).fold(0.0f64, |m, i| {
            let w = v.lattice.point_to_world(layout.point(i));
            m.max((s.value(w) - v.grid.data()[i] as f64).abs())
        });
        println!("{filter:?}: {:?}, max error {worst:.1e}", s.report());
        // Measured 7.8e-16 (linear: no solve), 1.5e-6 (quintic), 1.2e-6 (FCC): the solve's
        // tolerance 1e-6 and the f32 coefficients.
        assert!(worst <= 4.5e-6, "{filter:?}: max error {worst}");
        assert!(
            (s.report().max_sample_error - worst).abs() <= 1e-6,
            "{filter:?}"
        );
    }
}

/// A polynomial of each degree up to 4 in world coordinates, of values about 1 over the
/// box of `spline_volume(_, 16, _)` (world 0 to 17.6 per axis).
fn polynomial(degree: usize) -> impl Fn([f64; 3]) -> f64 + Sync {
    move |w: [f64; 3]| {
        let d = w.map(|c| (c - 8.8) / 8.8);
        let mut v = 0.3 + 0.2 * d[0] - 0.1 * d[1] + 0.05 * d[2];
        if degree >= 2 {
            v += 0.4 * d[0] * d[1] + 0.3 * d[2] * d[2];
        }
        if degree >= 3 {
            v += 0.5 * d[0] * d[1] * d[2] - 0.4 * d[1] * d[1] * d[2] + 0.3 * d[0].powi(3);
        }
        if degree >= 4 {
            v += 0.5 * d[0] * d[0] * d[1] * d[1] - 0.4 * d[2].powi(4);
        }
        v
    }
}

#[test]
fn reproduces_polynomials_of_its_order_away_from_the_faces() {
    // Orders: linear reproduces degree 1, the FCC six-direction spline degree 2, the
    // quintic degree 3. Beyond the box the coefficients are 0, so the faces bend the
    // interpolant; the difference decays inwards.
    for (filter, degree) in [
        (BoxFilter::BccLinear, 1),
        (BoxFilter::FccSix, 2),
        (BoxFilter::BccQuintic, 3),
    ] {
        let f = polynomial(degree);
        let v = spline_volume(filter, 16, &f);
        let s = solve_to(&v, filter, 1e-10);
        let mut rng = Rng(3);
        let mut by_depth = [0.0f64; 8];
        for _ in 0..3000 {
            let w = point_inside(&mut rng, &v, 0.0);
            let d = (depth_in_box(&v, w).floor() as usize).min(7);
            by_depth[d] = by_depth[d].max((s.value(w) - f(w)).abs());
        }
        println!("{filter:?} degree {degree}: max error by cube sides from the faces {by_depth:?}");
        let g = polynomial(degree + 1);
        let v2 = spline_volume(filter, 16, &g);
        let s2 = solve_to(&v2, filter, 1e-10);
        let mut rng = Rng(3);
        let mut beyond = 0.0f64;
        for _ in 0..3000 {
            let w = point_inside(&mut rng, &v2, 7.0);
            beyond = beyond.max((s2.value(w) - g(w)).abs());
        }
        println!(
            "{filter:?} degree {}: max error 7 cube sides inside {beyond:.1e}",
            degree + 1
        );
        // Measured from 7 cube sides inside: 4.0e-9 (linear), 3.0e-9 (FCC), 7.5e-9 (quintic).
        assert!(by_depth[7] <= 2.2e-8, "{filter:?}: {by_depth:?}");
        // One degree more is not reproduced: the test can tell.
        assert!(
            beyond >= 10.0 * by_depth[7],
            "{filter:?}: {beyond} vs {by_depth:?}"
        );
    }
}

#[test]
fn gradient_matches_central_differences() {
    let smooth = |w: [f64; 3]| (0.5 * w[0] + 0.3 * w[1]).sin() * (0.4 * w[2]).cos() + 0.1 * w[0];
    for filter in BoxFilter::ALL {
        let v = spline_volume(filter, 6, smooth);
        let s = solve(&v, filter);
        // The linear spline's gradient jumps across its cells' faces.
        let worst = worst_gradient_error(
            &v,
            |w| s.value(w),
            |w| s.value_and_gradient(w),
            1e-5,
            filter == BoxFilter::BccLinear,
        );
        println!("{filter:?}: max |gradient − central difference| {worst:.1e}");
        // Measured 1.6e-10 (linear), 5.3e-10 (quintic), 5.9e-10 (FCC): the differences' own
        // truncation and rounding.
        assert!(worst <= 1.8e-9, "{filter:?}: {worst}");
    }
}

#[test]
fn outside_the_reach_is_zero_and_nan_stays_nan() {
    for filter in BoxFilter::ALL {
        let v = spline_volume(filter, 3, |w| 1.0 + w[0]);
        let s = solve(&v, filter);
        let hi = v.lattice.point_to_world(v.grid.layout().hi());
        let a = v.lattice.spacing();
        for p in [
            [hi[0] + 5.0 * a, 1.0, 1.0],
            [1e300, 0.0, 0.0],
            [f64::NEG_INFINITY, 1.0, 1.0],
        ] {
            assert_eq!(s.value_and_gradient(p), (0.0, [0.0; 3]), "{filter:?} {p:?}");
        }
        assert!(s.value([f64::NAN, 1.0, 1.0]).is_nan());
    }
}

#[test]
fn refuses_a_volume_of_another_lattice() {
    let v = volume(
        crate::lattice::LatticeKind::Fcc,
        1.0,
        [0.0; 3],
        [0; 3],
        [4; 3],
        |_| 1.0,
    );
    let err =
        BoxSpline::interpolate(&v, BoxFilter::BccQuintic, SolveOptions::default()).unwrap_err();
    assert!(err.to_string().contains("bcc"), "{err}");
}
