//! The analytic fields: exact solids at iso ½, analytic gradients, and ray intersections
//! against a brute-force march.

use latticeray::volume::synthetic::{AnalyticField, SyntheticSpec};
use proptest::prelude::*;

fn field(json: &str) -> Box<dyn AnalyticField> {
    SyntheticSpec::from_json(json).unwrap().field()
}

fn sphere() -> Box<dyn AnalyticField> {
    field(r#"{"kind": "sphere", "size": [32, 32, 32], "radius": 10, "center": [15, 16, 14.5]}"#)
}

fn torus() -> Box<dyn AnalyticField> {
    field(r#"{"kind": "torus", "size": [48, 48, 32], "major_radius": 12, "minor_radius": 5}"#)
}

fn marschner_lobb() -> Box<dyn AnalyticField> {
    field(r#"{"kind": "marschner_lobb", "size": [41, 41, 41]}"#)
}

fn phantom() -> Box<dyn AnalyticField> {
    field(r#"{"kind": "phantom", "size": [64, 64, 64]}"#)
}

fn all_fields() -> Vec<(&'static str, Box<dyn AnalyticField>)> {
    vec![
        ("sphere", sphere()),
        ("torus", torus()),
        ("marschner_lobb", marschner_lobb()),
        ("phantom", phantom()),
    ]
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    [v[0] / n, v[1] / n, v[2] / n]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// A direction from two angles.
fn direction(theta: f64, phi: f64) -> [f64; 3] {
    [
        theta.sin() * phi.cos(),
        theta.sin() * phi.sin(),
        theta.cos(),
    ]
}

#[test]
fn sphere_and_torus_are_exact_at_half() {
    let s = sphere();
    let t = torus();
    for i in 0..200 {
        let d = direction(0.1 + 0.0149 * i as f64, 0.37 * i as f64);
        // Sphere: centre + radius·d.
        let on = [15.0 + 10.0 * d[0], 16.0 + 10.0 * d[1], 14.5 + 10.0 * d[2]];
        assert!((s.value(on) - 0.5).abs() < 1e-12, "{on:?}");
        assert!(s.signed_distance(on).unwrap().abs() < 1e-12);
        let inside = [15.0 + 9.99 * d[0], 16.0 + 9.99 * d[1], 14.5 + 9.99 * d[2]];
        let outside = [
            15.0 + 10.01 * d[0],
            16.0 + 10.01 * d[1],
            14.5 + 10.01 * d[2],
        ];
        assert!(s.value(inside) > 0.5 && s.value(outside) < 0.5);
        // Torus: core point at angle φ, tube angle ψ, tube radius 5 (centre 23.5, 23.5, 15.5).
        let (phi, psi) = (0.61 * i as f64, 0.23 * i as f64);
        let at = |r: f64| {
            let rho = 12.0 + r * psi.cos();
            [
                23.5 + rho * phi.cos(),
                23.5 + rho * phi.sin(),
                15.5 + r * psi.sin(),
            ]
        };
        assert!((t.value(at(5.0)) - 0.5).abs() < 1e-12);
        assert!(t.signed_distance(at(5.0)).unwrap().abs() < 1e-12);
        assert!(t.value(at(4.99)) > 0.5 && t.value(at(5.01)) < 0.5);
        let n = t.surface_normal(at(5.0)).unwrap();
        let want = [psi.cos() * phi.cos(), psi.cos() * phi.sin(), psi.sin()];
        assert!(dot(n, want) > 1.0 - 1e-12);
    }
    assert!(marschner_lobb().signed_distance([3.0; 3]).is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn gradients_match_central_differences(
        which in 0usize..4,
        x in 0.0f64..1.0, y in 0.0f64..1.0, z in 0.0f64..1.0,
    ) {
        let fields = all_fields();
        let (name, f) = &fields[which];
        let m = f.world_max();
        let p = [x * m[0], y * m[1], z * m[2]];
        let g = f.gradient(p);
        let h = 1e-5;
        for a in 0..3 {
            let (mut lo, mut hi) = (p, p);
            lo[a] -= h;
            hi[a] += h;
            let fd = (f.value(hi) - f.value(lo)) / (2.0 * h);
            prop_assert!((fd - g[a]).abs() <= 1e-6 * (1.0 + g[a].abs()),
                "{} at {:?} axis {}: analytic {} fd {}", name, p, a, g[a], fd);
        }
    }
}

/// The first t where the ray is in the object, by a march of `step` and bisection on the
/// inside test: the reference `intersect` must agree with.
fn brute_force(
    f: &dyn AnalyticField,
    iso: f64,
    o: [f64; 3],
    d: [f64; 3],
    t_max: f64,
    step: f64,
) -> Option<f64> {
    let inside = |t: f64| f.is_inside_at(iso, [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]]);
    if inside(0.0) {
        return Some(0.0);
    }
    let mut t = 0.0;
    while t < t_max {
        let next = (t + step).min(t_max);
        if inside(next) {
            let (mut a, mut b) = (t, next);
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if inside(m) {
                    b = m
                } else {
                    a = m
                }
            }
            return Some(b);
        }
        t = next;
    }
    None
}

/// A ray from outside the box (seeded by u) towards a point of the inner half of the box,
/// with a non-unit direction.
fn ray(f: &dyn AnalyticField, u: [f64; 6]) -> ([f64; 3], [f64; 3]) {
    let m = f.world_max();
    let target = [0, 1, 2].map(|a| m[a] * (0.25 + 0.5 * u[a]));
    let d = direction(
        u[3] * std::f64::consts::PI,
        u[4] * 2.0 * std::f64::consts::PI,
    );
    let back = 1.2 * (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    let scale = 0.5 + 2.0 * u[5];
    let origin = [0, 1, 2].map(|a| target[a] - back * d[a]);
    (origin, d.map(|c| c * scale))
}

fn check_ray(
    name: &str,
    f: &dyn AnalyticField,
    o: [f64; 3],
    d: [f64; 3],
    step_world: f64,
) -> Result<(), TestCaseError> {
    let iso = f.iso();
    let len = dot(d, d).sqrt();
    let t_max = 1e3;
    let hit = f.intersect(o, d, 0.0, t_max);
    let reference = brute_force(f, iso, o, d, t_max.min(400.0 / len), step_world / len);
    match (hit, reference) {
        (None, None) => {}
        (Some(h), Some(r)) => {
            prop_assert!(
                (h.t - r).abs() <= 2.0 * step_world / len,
                "{name}: t {} vs brute force {r}",
                h.t
            );
            let p = h.point;
            for a in 0..3 {
                prop_assert!((p[a] - (o[a] + h.t * d[a])).abs() < 1e-9);
            }
            prop_assert!((dot(h.normal, h.normal) - 1.0).abs() < 1e-12);
            let m = f.world_max();
            let on_face = (0..3).any(|a| p[a].abs() < 1e-9 || (p[a] - m[a]).abs() < 1e-9);
            if !on_face {
                prop_assert!(
                    (f.value(p) - iso).abs() < 1e-9,
                    "{name}: value {} at hit",
                    f.value(p)
                );
                let g = unit(f.gradient(p).map(|c| -c));
                prop_assert!(
                    dot(g, h.normal) > 1.0 - 1e-9,
                    "{name}: normal {:?} vs {:?}",
                    h.normal,
                    g
                );
            }
        }
        (h, r) => prop_assert!(false, "{name}: intersect {h:?} vs brute force {r:?}"),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(40))]

    #[test]
    fn intersections_agree_with_brute_force(
        which in 0usize..4,
        u in proptest::array::uniform6(0.0f64..1.0),
    ) {
        let fields = all_fields();
        let (name, f) = &fields[which];
        let (o, d) = ray(f.as_ref(), u);
        check_ray(name, f.as_ref(), o, d, 2e-3)?;
    }
}

#[test]
fn marschner_lobb_ray_grazing_a_ripple_crest() {
    // Found by proptest: the first crossing is a chord shorter than the probe step.
    let f = marschner_lobb();
    let u = [
        0.20965537570263046,
        0.35268196342356745,
        0.8540540087274525,
        0.5724984559153682,
        0.2088988230121419,
        0.0,
    ];
    let (o, d) = ray(f.as_ref(), u);
    check_ray("marschner_lobb", f.as_ref(), o, d, 2e-3).unwrap();
}

#[test]
fn rays_that_miss_and_grazing_rays() {
    let s = sphere();
    // Parallel to x, 10.5 from the centre in y: misses; 9.5: hits at x = 15 − √(100 − 90.25).
    assert!(s
        .intersect([-5.0, 26.5, 14.5], [1.0, 0.0, 0.0], 0.0, f64::INFINITY)
        .is_none());
    let h = s
        .intersect([-5.0, 25.5, 14.5], [2.0, 0.0, 0.0], 0.0, f64::INFINITY)
        .unwrap();
    assert!((h.point[0] - (15.0 - 9.75f64.sqrt())).abs() < 1e-12);
    assert!((h.t - (20.0 - 9.75f64.sqrt()) / 2.0).abs() < 1e-12);
    // t_max before the sphere: no hit.
    assert!(s
        .intersect([-5.0, 25.5, 14.5], [2.0, 0.0, 0.0], 0.0, 3.0)
        .is_none());
    // Torus: through the hole along the axis is a miss; along x through the centre the
    // first hit is the outer equator at ρ = 17.
    let t = torus();
    assert!(t
        .intersect([23.5, 23.5, -10.0], [0.0, 0.0, 1.0], 0.0, 1e3)
        .is_none());
    let h = t
        .intersect([-10.0, 23.5, 15.5], [1.0, 0.0, 0.0], 0.0, 1e3)
        .unwrap();
    assert!((h.point[0] - 6.5).abs() < 1e-10, "{h:?}");
    assert!(dot(h.normal, [-1.0, 0.0, 0.0]) > 1.0 - 1e-12);
    // Tangent to the top of the tube (z = 15.5 + 5) and 1e-6 below it.
    let top = t
        .intersect([-10.0, 23.5 + 12.0, 20.5 - 1e-6], [1.0, 0.0, 0.0], 0.0, 1e3)
        .unwrap();
    let rho = 12.0 + (25.0 - (5.0f64 - 1e-6).powi(2)).sqrt();
    let want = 23.5 - (rho * rho - 144.0).sqrt();
    assert!((top.point[0] - want).abs() < 1e-6, "{top:?} vs x = {want}");
    assert!((t.value(top.point) - 0.5).abs() < 1e-9);
}

#[test]
fn the_box_closes_the_object() {
    // A ball bigger than the box: the object is the box itself.
    let big = field(r#"{"kind": "sphere", "size": [16, 16, 16], "radius": 40}"#);
    let h = big
        .intersect([-3.0, 5.0, 6.0], [0.5, 0.0, 0.0], 0.0, 100.0)
        .unwrap();
    assert_eq!(
        (h.t, h.point, h.normal),
        (6.0, [0.0, 5.0, 6.0], [-1.0, 0.0, 0.0])
    );
    let h = big
        .intersect([5.0, 20.0, 6.0], [0.1, -1.0, 0.1], 0.0, 100.0)
        .unwrap();
    assert_eq!((h.t, h.normal), (5.0, [0.0, 1.0, 0.0]));
    assert!(!big.is_inside_at(0.5, [-0.1, 5.0, 5.0]) && big.is_inside_at(0.5, [0.0, 5.0, 5.0]));
    // A ray along the face outside the box misses.
    assert!(big
        .intersect([-0.5, -3.0, 6.0], [0.0, 1.0, 0.0], 0.0, 100.0)
        .is_none());
    // A sphere cut by the box face z = 0: entering there inside the ball gives the face.
    let cut =
        field(r#"{"kind": "sphere", "size": [32, 32, 32], "radius": 8, "center": [16, 16, 2]}"#);
    let h = cut
        .intersect([16.0, 16.0, -5.0], [0.0, 0.0, 1.0], 0.0, 100.0)
        .unwrap();
    assert_eq!((h.t, h.normal), (5.0, [0.0, 0.0, -1.0]));
    // … while a ray entering the face outside the ball hits the sphere.
    let h = cut
        .intersect([16.0, 30.0, -5.0], [0.0, -0.6, 0.8], 0.0, 100.0)
        .unwrap();
    assert!(
        (cut.value(h.point) - 0.5).abs() < 1e-12 && h.point[2] > 0.0,
        "{h:?}"
    );
    // A ray starting inside the object reports its start, with the surface normal.
    let s = sphere();
    let h = s
        .intersect([15.0, 16.0, 18.5], [1.0, 0.0, 0.0], 2.0, 100.0)
        .unwrap();
    assert_eq!(h.t, 2.0);
    assert_eq!(h.point, [17.0, 16.0, 18.5]);
    assert!(dot(h.normal, unit([2.0, 0.0, 4.0])) > 1.0 - 1e-12);
    // Every field is closed by its box: below its values the whole box is object and the
    // ray hits the face it enters by; above them nothing is object.
    for (name, f) in all_fields() {
        let h = f.intersect_at(-1.0, [-2.0, 10.0, 10.0], [1.0, 0.0, 0.0], 0.0, 100.0);
        let h = h.unwrap_or_else(|| panic!("{name}"));
        assert_eq!((h.t, h.normal), (2.0, [-1.0, 0.0, 0.0]), "{name}");
        assert!(f
            .intersect_at(2.0, [-2.0, 10.0, 10.0], [1.0, 0.0, 0.0], 0.0, 100.0)
            .is_none());
    }
}

#[test]
fn other_isos_are_exact_for_sphere_and_torus() {
    for (name, f) in [("sphere", sphere()), ("torus", torus())] {
        for iso in [0.2, 0.8] {
            for i in 0..20 {
                let u = [
                    0.13 * i as f64 % 1.0,
                    0.29 * i as f64 % 1.0,
                    0.71 * i as f64 % 1.0,
                    0.37,
                    0.05 * i as f64,
                    0.5,
                ];
                let (o, d) = ray(f.as_ref(), u);
                if let Some(h) = f.intersect_at(iso, o, d, 0.0, 1e3) {
                    assert!(
                        (f.value(h.point) - iso).abs() < 1e-9,
                        "{name} iso {iso}: {h:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn phantom_outer_surface_is_the_skull() {
    // Along x through the centre the head starts near u = −0.69 (world 31.5·(1 − 0.69)).
    let p = phantom();
    let h = p
        .intersect([-5.0, 31.5, 31.5], [1.0, 0.0, 0.0], 0.0, 1e3)
        .unwrap();
    let skull = 31.5 * (1.0 - 0.69);
    assert!((h.point[0] - skull).abs() < 2.0, "{h:?}");
    assert!(dot(h.normal, [-1.0, 0.0, 0.0]) > 0.999);
    // Brain ≈ 0.2, ventricle (centre of ellipsoid 3) ≈ 0, outside 0, skull shell ≈ 1 at 256³.
    assert!((p.value([31.5, 31.5, 31.5]) - 0.2).abs() < 0.01);
    assert!(p.value([31.5 * 0.78, 31.5, 31.5 * 0.75]).abs() < 0.02);
    assert!(p.value([1.0, 1.0, 1.0]).abs() < 1e-12);
    let fine = field(r#"{"kind": "phantom", "size": [512, 512, 512]}"#);
    let x = 255.5 * (1.0 - 0.676);
    assert!(
        (fine.value([x, 255.5, 255.5]) - 1.0).abs() < 0.05,
        "{}",
        fine.value([x, 255.5, 255.5])
    );
}
