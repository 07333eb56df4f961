//! Cameras at their limits: up parallel to the view (a clear error), fovs near 0° and
//! 180°, images of 1×1, of MAX_IMAGE_SIDE on one side, and (full suite only) of
//! MAX_IMAGE_SIDE² over a 2×2×2 volume.

use serde_json::{json, Value};

use crate::job::scene::MAX_IMAGE_SIDE;
use crate::volume::CubicVolume;

use super::cases::{sphere_scene, Expect, StressCase, LATTICES};
use super::check::{Hits, Tolerance};
use super::Suite;

const GROUP: &str = "camera";
const N: usize = 12;
const C: f64 = (N - 1) as f64 / 2.0;
/// About twice the group's worst figures, which tests/integration/stress_suite.rs prints.
const TOLERANCE: Tolerance = Tolerance {
    hits: Hits::AtLeast(0.05),
    normal_mean_deg: 5.0,
    silhouette: 0.008,
    depth_p95: 0.8,
};

fn sphere(camera: Value, image: [u32; 2]) -> Value {
    sphere_scene(
        crate::lattice::LatticeKind::Bcc,
        "gradient",
        N,
        camera,
        image,
    )
}

fn error_cases() -> Vec<StressCase> {
    let target = [C, C, C];
    let cases: [(&str, Value, [u32; 2], &'static [&'static str]); 9] = [
        (
            "up parallel to the view direction",
            json!({"eye": [C, C, 40.0], "target": target, "up": [0, 0, 1]}),
            [4, 4],
            &["up", "parallel"],
        ),
        (
            "up antiparallel to the view direction",
            json!({"eye": [C, C, 40.0], "target": target, "up": [0, 0, 7]}),
            [4, 4],
            &["up", "parallel"],
        ),
        (
            "up zero",
            json!({"eye": [40, 0, 0], "target": target, "up": [0, 0, 0]}),
            [4, 4],
            &["up"],
        ),
        (
            "eye at the target",
            json!({"eye": target, "target": target}),
            [4, 4],
            &["eye", "target"],
        ),
        (
            "fov 0°",
            json!({"eye": [40, 0, 0], "target": target, "fov_deg": 0}),
            [4, 4],
            &["fov"],
        ),
        (
            "fov 180°",
            json!({"eye": [40, 0, 0], "target": target, "fov_deg": 180}),
            [4, 4],
            &["fov"],
        ),
        (
            "image 0 wide",
            json!({"eye": [40, 0, 0], "target": target}),
            [0, 4],
            &["width"],
        ),
        (
            "image one over the largest side",
            json!({"eye": [40, 0, 0], "target": target}),
            [MAX_IMAGE_SIDE + 1, 1],
            &["width", "8192"],
        ),
        (
            "eye at 1e300 (target − eye overflows)",
            json!({"eye": [1e300, 1e300, 0], "target": target}),
            [2, 2],
            &["eye", "too far"],
        ),
    ];
    cases
        .into_iter()
        .map(|(name, camera, image, words)| {
            StressCase::scene(
                GROUP,
                name.to_string(),
                sphere(camera, image),
                Expect::Error(words),
            )
        })
        .collect()
}

fn fov_and_size_cases() -> Vec<StressCase> {
    let eye = [C + 30.0, C - 20.0, C + 15.0];
    let target = [C, C, C];
    let mut out = Vec::new();
    for fov in [1e-6, 1e-3, 0.5, 170.0, 179.9, 179.999_999] {
        // Near 0° the view holds a tiny piece of the sphere (every pixel hits); near 180°
        // the sphere shrinks to a few pixels.
        let hits = if fov < 1.0 {
            Hits::AtLeast(1.0)
        } else {
            Hits::Any
        };
        let tol = Tolerance { hits, ..TOLERANCE };
        out.push(StressCase::scene(
            GROUP,
            format!("fov {fov}°"),
            sphere(
                json!({"eye": eye, "target": target, "fov_deg": fov}),
                [15, 15],
            ),
            Expect::Render(tol),
        ));
    }
    for kind in LATTICES {
        out.push(StressCase::scene(
            GROUP,
            format!("{kind} 1×1 image"),
            sphere_scene(
                kind,
                "moments",
                N,
                json!({"eye": eye, "target": target}),
                [1, 1],
            ),
            Expect::Render(TOLERANCE.with_hits(Hits::AtLeast(1.0))),
        ));
    }
    // Orthographic, the long side spanning 2.5 radii: the sphere crosses the strip.
    let r = (N - 1) as f64 / 3.0;
    let long = MAX_IMAGE_SIDE as f64;
    for (image, height) in [
        ([MAX_IMAGE_SIDE, 1], 2.5 * r / long),
        ([1, MAX_IMAGE_SIDE], 2.5 * r),
    ] {
        let camera = json!({"eye": eye, "target": target, "projection": "orthographic",
                            "height": height});
        out.push(StressCase::scene(
            GROUP,
            format!("{}×{} image", image[0], image[1]),
            sphere(camera, image),
            Expect::Render(TOLERANCE.with_hits(Hits::AtLeast(0.05))),
        ));
    }
    out
}

/// MAX_IMAGE_SIDE² over a 2×2×2 volume seen small (colour only: ~200 MB of pixels).
fn largest_image_case() -> StressCase {
    let volume = CubicVolume::new(
        [2, 2, 2],
        [1.0; 3],
        vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    );
    let scene = json!({
        "lattice": {"kind": "bcc"},
        "camera": {"eye": [8, -6, 5], "target": [0.5, 0.5, 0.5], "fov_deg": 30},
        "image": {"width": MAX_IMAGE_SIDE, "height": MAX_IMAGE_SIDE},
        "outputs": ["color"]
    });
    StressCase::cubic(
        GROUP,
        format!("{MAX_IMAGE_SIDE}×{MAX_IMAGE_SIDE} image of a 2×2×2 volume"),
        volume,
        scene,
        Expect::Render(Tolerance::LOOSE),
    )
}

pub fn cases(suite: Suite) -> Vec<StressCase> {
    let mut out = error_cases();
    out.extend(fov_and_size_cases());
    if suite == Suite::Full {
        out.push(largest_image_case());
    }
    out
}
