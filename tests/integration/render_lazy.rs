//! Coefficients on first use: a surface whose band coefficients are left for the first
//! reader (the job's path with the gradient estimator) renders the same frame as one
//! whose coefficients were estimated at the build, and gives the same coefficients when
//! something reads them. Samples where the surface can be: a cubic input thresholded
//! block by block renders the frame of the same input resampled whole.

use std::sync::Arc;

use latticeray::job::pipeline::{
    build_surface, build_surface_on_sides, lattice_volume, render_options, spline_on_lattice,
    OnLattice,
};
use latticeray::job::{load_volume, Scene, VolumeInput};
use latticeray::render::raycast::render;
use latticeray::render::{Camera, Lights};
use latticeray::surface::{EstimatorSource, Reconstruction, Surface, SurfaceParams};
use latticeray::volume::bspline::BSpline;
use latticeray::volume::{Cancel, CubicVolume};
use serde_json::json;

/// A smooth blob with ripples on a 40³ grid, as a raw f32 file would give it.
fn rippled_blob() -> CubicVolume {
    let n = 40usize;
    let data = (0..n * n * n)
        .map(|i| {
            let p = [i % n, (i / n) % n, i / (n * n)].map(|c| c as f64 - 19.5);
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            (0.5 + 0.5 * (13.0 - r + 1.5 * (p[0] * 0.4).sin() * (p[1] * 0.3).cos()).tanh()) as f32
        })
        .collect();
    CubicVolume::new([n; 3], [1.0; 3], data)
}

/// The blob's scene on a lattice, 96² with depth and normal.
fn blob_scene(kind: &str, density: f64) -> Scene {
    Scene::from_json(
        &json!({
            "volume": {"synthetic": {"kind": "sphere", "size": [40, 40, 40]}},
            "lattice": {"kind": kind, "density": density},
            "iso": 0.5,
            "camera": {"eye": [90, -60, 70], "target": [19.5, 19.5, 19.5], "fov_deg": 30},
            "image": {"width": 96, "height": 96},
            "outputs": ["color", "depth", "normal"]
        })
        .to_string(),
    )
    .unwrap()
}

/// The input resampled whole onto the scene's lattice, and the job's surface of it.
fn resampled_surface(input: &VolumeInput, scene: &Scene) -> (OnLattice, Surface) {
    let on = lattice_volume(input, scene, Cancel::NEVER).unwrap();
    let surface =
        build_surface(input, &on.volume, on.spline.as_ref(), scene, Cancel::NEVER).unwrap();
    (on, surface)
}

#[test]
fn coefficients_left_for_first_use_render_the_same_frame() {
    let cubic = Arc::new(rippled_blob());
    for kind in ["bcc", "fcc"] {
        let (scene, input) = (blob_scene(kind, 1.0), VolumeInput::Cubic(cubic.clone()));
        let (on, lazy) = resampled_surface(&input, &scene);
        assert!(!lazy.has_coefficients(), "{kind}");

        let spline = Arc::new(BSpline::interpolate(&cubic).unwrap());
        let params = SurfaceParams {
            iso: 0.5,
            offset: 0.0,
            world_max: cubic.world_max(),
        };
        let a = on.volume.lattice.spacing();
        let eager = Surface::build(&on.volume, &EstimatorSource::Gradient(&*spline), &params)
            .unwrap()
            .with_reconstruction(Reconstruction::new(spline, 0.5, params.world_max, a));
        assert!(eager.has_coefficients());

        let camera = Camera::new(&scene.views()[0], 96, 96).unwrap();
        let lights = Lights::new(&scene.lights).unwrap();
        let opts = render_options(&scene, &lights, true, true);
        let (lazy_frame, lazy_stats) = render(&lazy, &camera, &opts, &|_| true).unwrap();
        let (eager_frame, eager_stats) = render(&eager, &camera, &opts, &|_| true).unwrap();
        assert!(lazy_stats.hits > 1000, "{kind}: {} hits", lazy_stats.hits);
        assert_eq!(lazy_stats.hits, eager_stats.hits, "{kind}");
        assert!(lazy_frame == eager_frame, "{kind}: the frames differ");
        // The render never read the coefficients; asked for, they are the eager ones.
        assert!(!lazy.has_coefficients(), "{kind}");
        assert_eq!(lazy.band().keys(), eager.band().keys(), "{kind}");
        assert_eq!(
            lazy.band().coefficients(),
            eager.band().coefficients(),
            "{kind}"
        );
        assert_eq!(lazy.fallback_cells(), eager.fallback_cells(), "{kind}");
    }
    // The job's own path: the same file renders alike twice and says what it skipped.
    let dir = std::env::temp_dir().join(format!("latticeray-lazy-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("blob.f32");
    let bytes: Vec<u8> = cubic.data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&path, bytes).unwrap();
    let scene = Scene::from_json(
        &json!({
            "volume": {"file": {"path": path, "dims": [40, 40, 40], "dtype": "f32"}},
            "iso": 0.5,
            "camera": {"eye": [90, -60, 70], "target": [19.5, 19.5, 19.5]},
            "image": {"width": 64, "height": 64}
        })
        .to_string(),
    )
    .unwrap();
    let file = load_volume(&scene.volume).unwrap();
    let out = latticeray::job::run(&scene, &file, &|_| true).unwrap();
    assert!(out.stats.skipped["coefficients"].contains("reconstruction"));
    assert!(out.stats.skipped["samples"].contains("straddles iso"));
    assert!(out.stats.hits > 500, "{}", out.stats.hits);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_thresholded_input_renders_the_frame_of_the_whole_resampling() {
    let cubic = Arc::new(rippled_blob());
    for (kind, density) in [("bcc", 1.0), ("fcc", 2.0), ("cc", 1.5)] {
        let (scene, input) = (blob_scene(kind, density), VolumeInput::Cubic(cubic.clone()));
        let (_, whole) = resampled_surface(&input, &scene);
        let (placement, spline) = spline_on_lattice(&cubic, &scene, Cancel::NEVER)
            .unwrap()
            .expect("not the input grid");
        let (sparse, counts) =
            build_surface_on_sides(&placement, &Arc::new(spline), &scene, Cancel::NEVER).unwrap();
        // Small as it is, a third of its blocks lie wholly on one side.
        assert!(
            4 * counts.evaluated < 3 * placement.layout.len(),
            "{kind}: {counts:?}"
        );
        assert_eq!(sparse.band().keys(), whole.band().keys(), "{kind}");

        let camera = Camera::new(&scene.views()[0], 96, 96).unwrap();
        let lights = Lights::new(&scene.lights).unwrap();
        let opts = render_options(&scene, &lights, true, true);
        let (a, a_stats) = render(&sparse, &camera, &opts, &|_| true).unwrap();
        let (b, b_stats) = render(&whole, &camera, &opts, &|_| true).unwrap();
        assert!(a_stats.hits > 1000, "{kind}: {} hits", a_stats.hits);
        assert_eq!(a_stats.hits, b_stats.hits, "{kind}");
        assert!(a == b, "{kind}: the frames differ");
    }
}
