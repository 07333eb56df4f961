//! The occupied blocks' screen footprint leaves every camera ray's hit as it was: a ray
//! outside the footprint hits nothing, and a ray traced only over its bin's span hits the
//! same point with the same normal as one traced over the whole box.

use latticeray::job::pipeline::{build_surface, lattice_volume};
use latticeray::job::{load_volume, Scene};
use latticeray::render::antialias::sample_positions;
use latticeray::render::{BlockFootprint, Camera};
use latticeray::surface::HitFinder;
use latticeray::volume::Cancel;
use serde_json::{json, Value};

/// Checks every 2×2 sample ray of the scene against a footprint built for
/// `rays_per_pixel`; returns the rays outside it, those that hit, and whether it projected
/// groups of blocks.
fn check(scene: Value, rays_per_pixel: usize) -> (usize, usize, bool) {
    let scene = Scene::from_json(&scene.to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    let volume = lattice_volume(&input, &scene, Cancel::NEVER)
        .unwrap()
        .volume;
    let surface = build_surface(&input, &volume, None, &scene, Cancel::NEVER).unwrap();
    let (w, h) = (scene.image.width, scene.image.height);
    let camera = Camera::new(&scene.views()[0], w, h).unwrap();
    let footprint =
        BlockFootprint::new(&surface, &camera, rays_per_pixel).expect("the eye is well outside");
    let finder = HitFinder::new(&surface, scene.tracer);
    let (mut outside, mut hits) = (0, 0);
    for j in 0..h {
        for i in 0..w {
            for [x, y] in sample_positions(i, j, 2) {
                let ray = camera.ray_at(x, y);
                let whole = finder
                    .first_hit(ray.origin, ray.direction, 0.0, f64::INFINITY)
                    .unwrap();
                match footprint.span(x, y) {
                    None => {
                        outside += 1;
                        assert!(whole.hit.is_none(), "({x}, {y}) outside hits {whole:?}");
                    }
                    Some(span) => {
                        let part = finder
                            .first_hit_in_span(ray.origin, ray.direction, span)
                            .unwrap();
                        assert_eq!(part.hit, whole.hit, "({x}, {y}) span {span:?}");
                        assert!(part.steps <= whole.steps);
                        hits += part.hit.is_some() as usize;
                    }
                }
            }
        }
    }
    (outside, hits, footprint.grouped())
}

fn scene(kind: &str, tracer: &str, camera: Value) -> Value {
    json!({
        "volume": {"synthetic": {"kind": "phantom", "size": [40, 40, 40]}},
        "lattice": {"kind": kind, "density": 1},
        "iso": 0.1,
        "tracer": tracer,
        "camera": camera,
        "image": {"width": 48, "height": 40}
    })
}

#[test]
fn the_footprint_changes_no_hit() {
    let perspective = json!({"eye": [95, -60, 50], "target": [19.5, 19.5, 19.5], "fov_deg": 30});
    let ortho = json!({"eye": [70, -50, 40], "target": [19.5, 19.5, 19.5],
                       "projection": "orthographic", "height": 60});
    for kind in ["cc", "bcc", "fcc"] {
        for tracer in ["line", "walk"] {
            for camera in [&perspective, &ortho] {
                // Few rays a block project groups of blocks, many project blocks.
                for (rays_per_pixel, grouped) in [(1, true), (64, false)] {
                    let s = scene(kind, tracer, camera.clone());
                    let (outside, hits, g) = check(s, rays_per_pixel);
                    assert_eq!(g, grouped, "{kind} {tracer} {rays_per_pixel}");
                    // Both kinds of ray are there: the check can fail either way.
                    assert!(
                        outside > 1000 && hits > 1000,
                        "{kind} {tracer}: {outside} {hits}"
                    );
                }
            }
        }
    }
}

#[test]
fn no_footprint_for_an_eye_among_the_blocks() {
    let s = scene(
        "bcc",
        "line",
        json!({"eye": [19.5, 19.5, 19.5], "target": [40, 19.5, 19.5], "fov_deg": 60}),
    );
    let scene = Scene::from_json(&s.to_string()).unwrap();
    let input = load_volume(&scene.volume).unwrap();
    let volume = lattice_volume(&input, &scene, Cancel::NEVER)
        .unwrap()
        .volume;
    let surface = build_surface(&input, &volume, None, &scene, Cancel::NEVER).unwrap();
    let camera = Camera::new(&scene.views()[0], 16, 16).unwrap();
    assert!(BlockFootprint::new(&surface, &camera, 1).is_none());
}
