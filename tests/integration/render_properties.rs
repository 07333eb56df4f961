//! Properties of the camera, sample pattern and shading over random inputs.

use latticeray::geometry::{dot, length, normalize, sub};
use latticeray::render::antialias::sample_positions;
use latticeray::render::shading::to_rgb8;
use latticeray::render::{
    shade, Camera, CameraSpace, CameraSpec, LightSpec, Lights, Material, Projection,
};
use proptest::prelude::*;

fn vec3(range: f64) -> impl Strategy<Value = [f64; 3]> {
    prop::array::uniform3(-range..range)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn perspective_rays_are_unit_and_within_the_frustum(
        eye in vec3(100.0), target in vec3(100.0), up in vec3(1.0),
        fov in 1.0f64..170.0, w in 1u32..300, h in 1u32..300,
        x in 0.0f64..1.0, y in 0.0f64..1.0,
    ) {
        let spec = CameraSpec {
            eye, target, up, projection: Projection::Perspective, fov_deg: Some(fov), height: None,
            space: CameraSpace::World,
        };
        // Random eye/target/up may be degenerate (rejected: tested elsewhere).
        let Ok(camera) = Camera::new(&spec, w, h) else {
            return Err(TestCaseError::reject("degenerate camera"));
        };
        let ray = camera.ray_at(x * f64::from(w), y * f64::from(h));
        prop_assert_eq!(ray.origin, eye);
        prop_assert!((length(ray.direction) - 1.0).abs() < 1e-12);
        // The vertical angle from the view direction is at most fov/2.
        let along = dot(ray.direction, camera.forward());
        let vertical = dot(ray.direction, camera.up()).atan2(along).abs();
        prop_assert!(vertical <= (fov / 2.0).to_radians() + 1e-9);
        // The image centre looks straight ahead.
        let centre = camera.ray_at(f64::from(w) / 2.0, f64::from(h) / 2.0);
        prop_assert!(length(sub(centre.direction, camera.forward())) < 1e-12);
    }

    #[test]
    fn orthographic_origins_lie_on_the_image_plane(
        eye in vec3(100.0), target in vec3(100.0), up in vec3(1.0),
        height in 0.1f64..100.0, w in 1u32..300, h in 1u32..300,
        x in 0.0f64..1.0, y in 0.0f64..1.0,
    ) {
        let spec = CameraSpec {
            eye, target, up, projection: Projection::Orthographic, fov_deg: None, height: Some(height),
            space: CameraSpace::World,
        };
        let Ok(camera) = Camera::new(&spec, w, h) else {
            return Err(TestCaseError::reject("degenerate camera"));
        };
        let ray = camera.ray_at(x * f64::from(w), y * f64::from(h));
        prop_assert_eq!(ray.direction, camera.forward());
        let offset = sub(ray.origin, eye);
        prop_assert!(dot(offset, camera.forward()).abs() < 1e-9 * (1.0 + height));
        prop_assert!(dot(offset, camera.up()).abs() <= height / 2.0 + 1e-9);
    }

    #[test]
    fn samples_stay_inside_their_pixel(i in 0u32..10_000, j in 0u32..10_000, n in 1u32..=8) {
        for [x, y] in sample_positions(i, j, n) {
            prop_assert!(x >= f64::from(i) && x < f64::from(i + 1));
            prop_assert!(y >= f64::from(j) && y < f64::from(j + 1));
        }
    }

    #[test]
    fn shading_is_finite_and_in_range(
        normal in vec3(1.0), view in vec3(1.0), light in vec3(1.0),
        intensity in 0.0f64..10.0, shininess in 1.0f64..500.0,
    ) {
        let (Some(n), Some(v)) = (normalize(normal), normalize(view)) else {
            return Err(TestCaseError::reject("zero vector"));
        };
        prop_assume!(normalize(light).is_some());
        let lights = Lights::new(&[LightSpec { direction: light, intensity }]).unwrap();
        let m = Material { shininess, ..Material::default() };
        let c = shade(n, v, &lights, &m);
        for ch in c {
            prop_assert!((0.0..=1.0).contains(&ch));
        }
        // Never darker than the ambient term alone.
        let ambient = (m.ambient * m.color[0]) as f32;
        prop_assert!(c[0] >= ambient - 1e-6);
        // The 8-bit conversion keeps that order.
        prop_assert!(to_rgb8(c)[0] >= to_rgb8([ambient, 0.0, 0.0])[0]);
    }
}
