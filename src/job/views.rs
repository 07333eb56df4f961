//! The views of a job (CONTRACT.md "Several views in one job"): one `camera`, a list of
//! `cameras`, or a `camera` with an `orbit` that turns its eye about `target` around
//! `up`. Frame k of an orbit of N frames over D degrees is the camera turned by k·D/N
//! degrees (right-handed about `up`: counter-clockwise seen from above), so a full turn
//! (D = 360) never repeats its first frame; frame 0 is the camera itself.

use serde::{Deserialize, Serialize};

use crate::geometry::{add, cross, dot, normalize, sub};
use crate::render::camera::CameraSpec;

use super::scene::SceneError;

/// Most views one job renders.
pub const MAX_VIEWS: usize = 360;

/// `{"frames": N, "degrees": D}`: N views of the camera turned about its target.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrbitSpec {
    pub frames: u32,
    /// The whole turn, in degrees (default a full turn); negative turns clockwise.
    #[serde(default = "full_turn")]
    pub degrees: f64,
}

fn full_turn() -> f64 {
    360.0
}

fn invalid(field: &str, problem: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        field: field.to_string(),
        problem: problem.into(),
    }
}

/// Checks which of `camera`, `cameras` and `orbit` a scene gives, and their counts.
pub fn check(
    camera: Option<&CameraSpec>,
    cameras: Option<&[CameraSpec]>,
    orbit: Option<&OrbitSpec>,
) -> Result<(), SceneError> {
    match (camera, cameras) {
        (Some(_), Some(_)) => {
            return Err(invalid(
                "cameras",
                "give either `camera` (one view) or `cameras` (several), not both",
            ))
        }
        (None, None) => {
            return Err(invalid(
                "camera",
                "missing: give `camera` (one view, or an `orbit` of it) or `cameras` \
                 (several views)",
            ))
        }
        (None, Some(list)) if list.is_empty() || list.len() > MAX_VIEWS => {
            return Err(invalid(
                "cameras",
                format!("expected 1 to {MAX_VIEWS} cameras, got {}", list.len()),
            ))
        }
        _ => {}
    }
    if let Some(orbit) = orbit {
        if cameras.is_some() {
            return Err(invalid(
                "orbit",
                "turns the one `camera`; with `cameras` list every view instead",
            ));
        }
        if !(1..=MAX_VIEWS as u32).contains(&orbit.frames) {
            return Err(invalid(
                "orbit.frames",
                format!("expected 1 to {MAX_VIEWS} frames, got {}", orbit.frames),
            ));
        }
        if !orbit.degrees.is_finite() {
            return Err(invalid(
                "orbit.degrees",
                format!("must be finite, got {}", orbit.degrees),
            ));
        }
    }
    Ok(())
}

/// `v` turned by `angle` radians about the unit `axis` (Rodrigues).
fn rotate(v: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
    let (s, c) = angle.sin_cos();
    let k_x_v = cross(axis, v);
    let k_dot_v = dot(axis, v);
    std::array::from_fn(|i| v[i] * c + k_x_v[i] * s + axis[i] * k_dot_v * (1.0 - c))
}

/// The orbit's cameras in frame order; frame 0 is `camera` unchanged (and so is every
/// frame of a camera without an `up`, which the camera's own check refuses).
pub fn orbit(camera: &CameraSpec, orbit: &OrbitSpec) -> Vec<CameraSpec> {
    let axis = normalize(camera.up);
    let offset = sub(camera.eye, camera.target);
    (0..orbit.frames)
        .map(|k| match axis {
            Some(axis) if k > 0 => {
                let angle = (orbit.degrees * k as f64 / orbit.frames as f64).to_radians();
                CameraSpec {
                    eye: add(camera.target, rotate(offset, axis, angle)),
                    ..camera.clone()
                }
            }
            _ => camera.clone(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> CameraSpec {
        serde_json::from_str(r#"{"eye": [10, 0, 3], "target": [0, 0, 0]}"#).unwrap()
    }

    #[test]
    fn a_full_turn_spaces_its_frames_evenly_and_does_not_repeat_the_first() {
        let views = orbit(
            &camera(),
            &OrbitSpec {
                frames: 4,
                degrees: 360.0,
            },
        );
        assert_eq!(views.len(), 4);
        assert_eq!(views[0], camera());
        let expected = [
            [10.0, 0.0, 3.0],
            [0.0, 10.0, 3.0],
            [-10.0, 0.0, 3.0],
            [0.0, -10.0, 3.0],
        ];
        for (view, eye) in views.iter().zip(expected) {
            for (got, want) in view.eye.iter().zip(eye) {
                assert!((got - want).abs() < 1e-12, "{:?}", view.eye);
            }
            assert_eq!(view.target, [0.0; 3]);
            assert_eq!(view.up, [0.0, 0.0, 1.0]);
        }
    }

    #[test]
    fn a_negative_turn_goes_clockwise() {
        let views = orbit(
            &camera(),
            &OrbitSpec {
                frames: 2,
                degrees: -180.0,
            },
        );
        // Half of −180° is a quarter turn clockwise seen from above: +x to −y.
        assert!((views[1].eye[1] + 10.0).abs() < 1e-12, "{:?}", views[1].eye);
        assert!(views[1].eye[0].abs() < 1e-12, "{:?}", views[1].eye);
        let quarter = orbit(
            &camera(),
            &OrbitSpec {
                frames: 2,
                degrees: -90.0,
            },
        );
        assert!((quarter[1].eye[1] + 7.0710678118654755).abs() < 1e-12);
    }

    #[test]
    fn each_bad_combination_names_its_field() {
        let c = camera();
        let one = [c.clone()];
        let many = vec![c.clone(); MAX_VIEWS + 1];
        let orbit_of = |frames, degrees| OrbitSpec { frames, degrees };
        type Case<'a> = (
            Option<&'a CameraSpec>,
            Option<&'a [CameraSpec]>,
            Option<OrbitSpec>,
            &'a str,
        );
        let cases: [Case<'_>; 7] = [
            (Some(&c), Some(&one), None, "cameras"),
            (None, None, None, "camera"),
            (None, Some(&[]), None, "cameras"),
            (None, Some(&many), None, "cameras"),
            (Some(&c), None, Some(orbit_of(0, 360.0)), "orbit.frames"),
            (None, Some(&one), Some(orbit_of(3, 360.0)), "orbit"),
            (Some(&c), None, Some(orbit_of(3, f64::NAN)), "orbit.degrees"),
        ];
        for (camera, cameras, orbit, field) in cases {
            match check(camera, cameras, orbit.as_ref()) {
                Err(SceneError::Invalid { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(check(Some(&c), None, Some(&orbit_of(361, 360.0))).is_err());
        assert!(check(Some(&c), None, Some(&orbit_of(360, 360.0))).is_ok());
        assert!(check(None, Some(&vec![c.clone(); MAX_VIEWS]), None).is_ok());
    }
}
