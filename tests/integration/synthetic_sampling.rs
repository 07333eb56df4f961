//! Sampling synthetic fields onto lattices and onto their cubic grid.

use std::time::Instant;

use latticeray::lattice::LatticeKind;
use latticeray::volume::synthetic::{sample_on_cubic, sample_on_lattice, SyntheticSpec};

fn spec(json: &str) -> SyntheticSpec {
    SyntheticSpec::from_json(json).unwrap()
}

#[test]
fn sample_count_is_density_times_size() {
    let s = spec(r#"{"kind": "sphere", "size": [100, 96, 104]}"#);
    let n = s.sample_count() as f64;
    for kind in LatticeKind::ALL {
        for density in [0.5, 1.0, 2.0] {
            let v = sample_on_lattice(&s, kind, density).unwrap();
            let ratio = v.grid.data().len() as f64 / (density * n);
            println!("{kind} ρ={density}: {ratio:.4} of density × size");
            assert!(
                (ratio - 1.0).abs() <= 0.05,
                "{kind} ρ={density}: ratio {ratio}"
            );
        }
    }
}

#[test]
fn samples_are_the_field_at_the_lattice_points() {
    let s =
        spec(r#"{"kind": "torus", "size": [30, 30, 20], "major_radius": 8, "minor_radius": 3}"#);
    let field = s.field();
    for kind in LatticeKind::ALL {
        let v = sample_on_lattice(&s, kind, 1.3).unwrap();
        let (lattice, grid) = (v.lattice, &v.grid);
        let max = s.world_max();
        for i in (0..grid.data().len()).step_by(97) {
            let p = grid.layout().point(i);
            let x = lattice.point_to_world(p);
            assert!(
                (0..3).all(|a| x[a] >= 0.0 && x[a] <= max[a] + 1e-9),
                "{x:?}"
            );
            assert_eq!(grid.data()[i], field.value(x) as f32);
        }
    }
}

#[test]
fn cubic_grid_samples_integer_points() {
    let s = spec(r#"{"kind": "marschner_lobb", "size": [9, 7, 5]}"#);
    let v = sample_on_cubic(&s);
    let field = s.field();
    assert_eq!((v.dims, v.spacing, v.len()), ([9, 7, 5], [1.0; 3], 315));
    for (i, j, k) in [(0, 0, 0), (8, 6, 4), (3, 5, 2), (8, 0, 4)] {
        assert_eq!(
            v.at(i, j, k),
            field.value([i as f64, j as f64, k as f64]) as f32
        );
    }
}

#[test]
fn marschner_lobb_128_equivalent_on_bcc() {
    let s = spec(r#"{"kind": "marschner_lobb", "size": [128, 128, 128]}"#);
    let start = Instant::now();
    let v = sample_on_lattice(&s, LatticeKind::Bcc, 1.0).unwrap();
    let took = start.elapsed();
    eprintln!(
        "ML 128³-equivalent on BCC: {} samples in {took:?}",
        v.grid.data().len()
    );
    let ratio = v.grid.data().len() as f64 / s.sample_count() as f64;
    assert!((ratio - 1.0).abs() < 0.05, "ratio {ratio}");
    assert!(v.grid.data().iter().all(|x| (0.0..=1.0).contains(x)));
}
