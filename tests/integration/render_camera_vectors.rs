//! The camera against every ray listed in tests/data/camera_vectors.json (a copy of the
//! contract's shared/camera_vectors.json, so a clean clone tests alone), and the listed first
//! hits against a closed-form ray–sphere intersection through those rays.

use latticeray::job::scene::{Scene, VolumeSpec};
use latticeray::render::{Camera, Ray};
use serde_json::Value;

const TOL: f64 = 1e-8;

fn vectors() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/camera_vectors.json"
    );
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

fn vec3(v: &Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|k| a[k].as_f64().unwrap())
}

fn assert_close(what: &str, got: [f64; 3], want: [f64; 3]) {
    for k in 0..3 {
        assert!(
            (got[k] - want[k]).abs() <= TOL,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

/// The sphere of a synthetic scene: centre (default (n − 1)/2) and radius.
fn sphere(scene: &Scene) -> ([f64; 3], f64) {
    let VolumeSpec::Synthetic(s) = &scene.volume else {
        panic!("expected a synthetic volume");
    };
    assert_eq!(s["kind"], "sphere");
    let size = vec3(&s["size"]);
    let centre = s.get("center").map_or(size.map(|n| (n - 1.0) / 2.0), vec3);
    (centre, s["radius"].as_f64().unwrap())
}

/// Closed-form first hit of a ray with a sphere seen from outside: (depth, outward normal).
fn hit_sphere(ray: &Ray, centre: [f64; 3], radius: f64) -> Option<(f64, [f64; 3])> {
    let oc = [0, 1, 2].map(|k| ray.origin[k] - centre[k]);
    let b: f64 = (0..3).map(|k| ray.direction[k] * oc[k]).sum();
    let c: f64 = oc.iter().map(|x| x * x).sum::<f64>() - radius * radius;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    if t < 0.0 {
        return None;
    }
    let p = ray.at(t);
    Some((t, [0, 1, 2].map(|k| (p[k] - centre[k]) / radius)))
}

#[test]
fn camera_and_first_hits_match_the_shared_vectors() {
    let data = vectors();
    let scenes = data["scenes"].as_array().unwrap();
    assert_eq!(scenes.len(), 2, "a perspective and an orthographic scene");
    let mut checked = 0;
    for entry in scenes {
        let scene = Scene::from_json(&entry["scene"].to_string()).unwrap();
        let camera = Camera::new(&scene.views()[0], scene.image.width, scene.image.height).unwrap();
        let (centre, radius) = sphere(&scene);
        let mut hits = 0;
        for px in entry["pixels"].as_array().unwrap() {
            let ij = px["pixel"].as_array().unwrap();
            let (i, j) = (
                ij[0].as_u64().unwrap() as u32,
                ij[1].as_u64().unwrap() as u32,
            );
            let ray = camera.pixel_ray(i, j);
            let what = format!("{:?} pixel ({i}, {j})", camera.projection());
            assert_close(&format!("{what} origin"), ray.origin, vec3(&px["origin"]));
            assert_close(
                &format!("{what} direction"),
                ray.direction,
                vec3(&px["direction"]),
            );
            match (hit_sphere(&ray, centre, radius), px["depth"].as_f64()) {
                (None, None) => assert!(px["normal"].is_null(), "{what}"),
                (Some((depth, normal)), Some(want)) => {
                    assert!(
                        (depth - want).abs() <= TOL,
                        "{what} depth {depth} vs {want}"
                    );
                    assert_close(&format!("{what} normal"), normal, vec3(&px["normal"]));
                    hits += 1;
                }
                (got, want) => panic!("{what}: hit {got:?}, listed depth {want:?}"),
            }
            checked += 1;
        }
        assert!(hits > 0, "each scene lists some hits");
    }
    assert_eq!(checked, 30);
}

#[test]
fn sub_pixel_rays_pass_between_neighbouring_centres() {
    // The ray at a pixel corner is the midpoint (before normalising) of the four centres
    // around it, so antialiasing samples lie on the same image plane.
    let data = vectors();
    for entry in data["scenes"].as_array().unwrap() {
        let scene = Scene::from_json(&entry["scene"].to_string()).unwrap();
        let camera = Camera::new(&scene.views()[0], scene.image.width, scene.image.height).unwrap();
        let a = camera.pixel_ray(3, 4);
        let b = camera.pixel_ray(4, 5);
        let mid = camera.ray_at(4.0, 5.0);
        let f = camera.forward();
        // Put each ray on the plane one unit along f from the eye (perspective) or compare
        // origins (orthographic, where all directions are f).
        let plane = |r: &Ray| {
            let s: f64 = (0..3).map(|k| r.direction[k] * f[k]).sum();
            [0, 1, 2].map(|k| r.origin[k] + r.direction[k] / s)
        };
        let (pa, pb, pm) = (plane(&a), plane(&b), plane(&mid));
        assert_close("corner", pm, [0, 1, 2].map(|k| (pa[k] + pb[k]) / 2.0));
    }
}
