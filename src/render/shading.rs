//! Surface shading: ambient plus Lambert diffuse plus Blinn–Phong specular from up to
//! `MAX_LIGHTS` directional lights, or a headlight when the scene has none.
//!
//! Colours are linear values in [0, 1]. The 8-bit output (`to_rgb8`) is gamma-free: each
//! channel is clamped to [0, 1] and scaled to 0..=255 as it is, with no sRGB transfer
//! curve, so image viewers show the shaded values as sRGB-ish colours directly.
//!
//! The normal is used as given (the outward normal): a light on the far side of the
//! surface contributes nothing, and there is no two-sided lighting.

use serde::{Deserialize, Serialize};

use crate::geometry::{add, dot, is_finite, normalize, scale};

use super::RenderError;

/// Most lights a scene may have.
pub const MAX_LIGHTS: usize = 8;

/// One entry of the scene's `"lights"`: `direction` points from the surface towards the
/// light (any non-zero length), `intensity` scales its diffuse and specular terms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpec {
    pub direction: [f64; 3],
    #[serde(default = "one")]
    pub intensity: f64,
}

fn one() -> f64 {
    1.0
}

/// A directional light with a unit direction (from the surface towards the light).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DirectionalLight {
    pub direction: [f64; 3],
    pub intensity: f64,
}

/// The lights of a scene, validated.
#[derive(Debug, Clone, PartialEq)]
pub enum Lights {
    /// No lights given: one light of intensity 1 at the eye, i.e. along −(ray direction).
    Headlight,
    /// 1 to `MAX_LIGHTS` directional lights.
    Directional(Vec<DirectionalLight>),
}

impl Lights {
    pub fn new(specs: &[LightSpec]) -> Result<Self, RenderError> {
        if specs.is_empty() {
            return Ok(Lights::Headlight);
        }
        if specs.len() > MAX_LIGHTS {
            return Err(RenderError::TooManyLights {
                count: specs.len(),
                max: MAX_LIGHTS,
            });
        }
        let lights = specs
            .iter()
            .enumerate()
            .map(|(index, s)| {
                let direction = normalize(s.direction).ok_or(RenderError::BadLightDirection {
                    index,
                    direction: s.direction,
                })?;
                if !(s.intensity.is_finite() && s.intensity >= 0.0) {
                    return Err(RenderError::BadLightIntensity {
                        index,
                        intensity: s.intensity,
                    });
                }
                Ok(DirectionalLight {
                    direction,
                    intensity: s.intensity,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Lights::Directional(lights))
    }

    /// The lights that shine on a surface seen along `view_dir` (unit, surface → eye).
    fn resolve(&self, view_dir: [f64; 3]) -> LightIter<'_> {
        match self {
            Lights::Headlight => LightIter::Headlight(Some(DirectionalLight {
                direction: view_dir,
                intensity: 1.0,
            })),
            Lights::Directional(v) => LightIter::Directional(v.iter()),
        }
    }
}

enum LightIter<'a> {
    Headlight(Option<DirectionalLight>),
    Directional(std::slice::Iter<'a, DirectionalLight>),
}

impl Iterator for LightIter<'_> {
    type Item = DirectionalLight;
    fn next(&mut self) -> Option<DirectionalLight> {
        match self {
            LightIter::Headlight(l) => l.take(),
            LightIter::Directional(it) => it.next().copied(),
        }
    }
}

/// x^e for the specular lobe: by squarings for the usual whole exponents, which are much
/// cheaper than `powf`, else `powf`.
fn blinn_power(x: f64, e: f64) -> f64 {
    if e.fract() == 0.0 && e <= 256.0 {
        x.powi(e as i32)
    } else {
        x.powf(e)
    }
}

/// The scene's `"material"`: base colour (linear RGB in [0, 1]) and the Phong weights.
/// Defaults: light grey 0.8, ambient 0.1, diffuse 0.8, specular 0.3, shininess 32.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Material {
    pub color: [f64; 3],
    pub ambient: f64,
    pub diffuse: f64,
    pub specular: f64,
    pub shininess: f64,
}

impl Default for Material {
    fn default() -> Self {
        Material {
            color: [0.8, 0.8, 0.8],
            ambient: 0.1,
            diffuse: 0.8,
            specular: 0.3,
            shininess: 32.0,
        }
    }
}

impl Material {
    /// Colour channels in [0, 1], weights finite and ≥ 0, shininess finite and ≥ 1.
    pub fn validate(&self) -> Result<(), RenderError> {
        let bad = |field, expected, value| RenderError::BadMaterial {
            field,
            expected,
            value,
        };
        for &c in &self.color {
            if !(0.0..=1.0).contains(&c) {
                return Err(bad("color", "in [0, 1]", c));
            }
        }
        for (field, v) in [
            ("ambient", self.ambient),
            ("diffuse", self.diffuse),
            ("specular", self.specular),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, "finite and ≥ 0", v));
            }
        }
        if !(self.shininess.is_finite() && self.shininess >= 1.0) {
            return Err(bad("shininess", "finite and ≥ 1", self.shininess));
        }
        Ok(())
    }
}

/// The colour of rays that hit nothing (linear RGB in [0, 1]; default black).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Background(pub [f64; 3]);

impl Background {
    pub fn validate(&self) -> Result<(), RenderError> {
        if self.0.iter().all(|c| (0.0..=1.0).contains(c)) {
            Ok(())
        } else {
            Err(RenderError::BadBackground(self.0))
        }
    }
}

/// Shade a surface point with every light fully visible. `normal` is the unit outward
/// normal, `view_dir` the unit vector from the surface towards the eye (−ray direction).
pub fn shade(
    normal: [f64; 3],
    view_dir: [f64; 3],
    lights: &Lights,
    material: &Material,
) -> [f32; 3] {
    shade_shadowed(normal, view_dir, lights, material, |_| 1.0)
}

/// Shade a surface point; `visibility(light)` is the caller's shadow factor for that light
/// (1 = unoccluded, 0 = in full shadow; values outside [0, 1] are clamped). It is asked
/// only for lights on the lit side of the surface, so shadow rays are traced only there.
pub fn shade_shadowed(
    normal: [f64; 3],
    view_dir: [f64; 3],
    lights: &Lights,
    material: &Material,
    mut visibility: impl FnMut(&DirectionalLight) -> f64,
) -> [f32; 3] {
    let mut diffuse = material.ambient;
    let mut specular = 0.0;
    for light in lights.resolve(view_dir) {
        let n_dot_l = dot(normal, light.direction);
        if n_dot_l <= 0.0 {
            continue;
        }
        let v = visibility(&light);
        let seen = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
        let strength = light.intensity * seen;
        if strength == 0.0 {
            continue;
        }
        diffuse += strength * material.diffuse * n_dot_l;
        // Blinn–Phong half vector; l + v = 0 (light exactly behind the eye's view) has none.
        if let Some(half) = normalize(add(light.direction, view_dir)) {
            let n_dot_h = dot(normal, half).max(0.0);
            specular += strength * material.specular * blinn_power(n_dot_h, material.shininess);
        }
    }
    let c = scale(material.color, diffuse);
    let out = [c[0] + specular, c[1] + specular, c[2] + specular];
    if !is_finite(out) {
        return [0.0; 3];
    }
    out.map(|x| x.clamp(0.0, 1.0) as f32)
}

/// A linear colour in [0, 1] as 8-bit RGB: clamped, ×255, rounded; no gamma curve.
pub fn to_rgb8(color: [f32; 3]) -> [u8; 3] {
    color.map(|c| {
        let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, 1.0) };
        (c * 255.0).round() as u8
    })
}

/// The background as 8-bit RGB.
pub fn background_rgb8(background: &Background) -> [u8; 3] {
    to_rgb8(background.0.map(|c| c as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blinn_power_agrees_with_powf() {
        for x in [0.0, 0.3, 0.77, 0.999, 1.0] {
            for e in [1.0, 16.0, 32.0, 33.5, 300.0] {
                let (a, b) = (blinn_power(x, e), f64::powf(x, e));
                assert!(
                    (a - b).abs() <= 1e-12 * b.max(1e-300),
                    "{x}^{e}: {a} vs {b}"
                );
            }
        }
    }

    const UP: [f64; 3] = [0.0, 0.0, 1.0];

    fn matte() -> Material {
        Material {
            color: [1.0, 0.5, 0.25],
            ambient: 0.0,
            diffuse: 1.0,
            specular: 0.0,
            shininess: 1.0,
        }
    }

    fn one_light(direction: [f64; 3], intensity: f64) -> Lights {
        Lights::new(&[LightSpec {
            direction,
            intensity,
        }])
        .unwrap()
    }

    #[test]
    fn lambert_cosine_law() {
        for deg in [0.0f64, 30.0, 60.0, 89.0] {
            let a = deg.to_radians();
            let lights = one_light([a.sin(), 0.0, a.cos()], 0.8);
            let c = shade(UP, UP, &lights, &matte());
            let expected = 0.8 * a.cos();
            assert!((f64::from(c[0]) - expected).abs() < 1e-6, "{deg}°: {c:?}");
            assert!((f64::from(c[1]) - 0.5 * expected).abs() < 1e-6);
            assert!((f64::from(c[2]) - 0.25 * expected).abs() < 1e-6);
        }
    }

    #[test]
    fn light_direction_length_does_not_matter() {
        let a = shade(UP, UP, &one_light([0.0, 1.0, 1.0], 1.0), &matte());
        let b = shade(UP, UP, &one_light([0.0, 7.0, 7.0], 1.0), &matte());
        assert_eq!(a, b);
    }

    #[test]
    fn light_behind_the_surface_leaves_only_ambient() {
        let m = Material {
            ambient: 0.2,
            specular: 1.0,
            ..matte()
        };
        for dir in [[0.0, 0.0, -1.0], [1.0, 0.0, -0.01], [0.0, 1.0, 0.0]] {
            let c = shade(UP, UP, &one_light(dir, 1.0), &m);
            assert_eq!(c, [0.2, 0.1, 0.05], "{dir:?}");
        }
    }

    #[test]
    fn headlight_lights_along_the_view() {
        let m = Material {
            specular: 0.0,
            ..Material::default()
        };
        let lights = Lights::new(&[]).unwrap();
        assert_eq!(lights, Lights::Headlight);
        let a = 40f64.to_radians();
        let view = [a.sin(), 0.0, a.cos()];
        let c = shade(UP, view, &lights, &m);
        let expected = 0.8 * (0.1 + 0.8 * a.cos());
        assert!((f64::from(c[0]) - expected).abs() < 1e-6, "{c:?}");
        // Same as an explicit light towards the eye.
        assert_eq!(c, shade(UP, view, &one_light(view, 1.0), &m));
    }

    #[test]
    fn specular_peaks_at_the_mirror_direction() {
        let m = Material {
            color: [0.0; 3],
            ambient: 0.0,
            diffuse: 0.0,
            specular: 0.5,
            shininess: 16.0,
        };
        let a = 30f64.to_radians();
        let light = one_light([a.sin(), 0.0, a.cos()], 1.0);
        let mirror = shade(UP, [-a.sin(), 0.0, a.cos()], &light, &m);
        assert!((mirror[0] - 0.5).abs() < 1e-6, "{mirror:?}");
        let off = shade(UP, [a.sin(), 0.0, a.cos()], &light, &m);
        assert!(off[0] < mirror[0]);
    }

    #[test]
    fn output_is_clamped() {
        let m = Material {
            color: [1.0; 3],
            ambient: 1.0,
            diffuse: 1.0,
            specular: 1.0,
            shininess: 1.0,
        };
        let lights = Lights::new(&vec![
            LightSpec {
                direction: UP,
                intensity: 5.0
            };
            MAX_LIGHTS
        ])
        .unwrap();
        assert_eq!(shade(UP, UP, &lights, &m), [1.0; 3]);
        assert_eq!(to_rgb8([1.5, -0.5, 0.5]), [255, 0, 128]);
        assert_eq!(to_rgb8([f32::NAN, 0.0, 1.0]), [0, 0, 255]);
    }

    #[test]
    fn shadow_factor_scales_each_light() {
        let lights = Lights::new(&[
            LightSpec {
                direction: UP,
                intensity: 0.5,
            },
            LightSpec {
                direction: [0.0, 0.0, -1.0],
                intensity: 0.5,
            },
            LightSpec {
                direction: [1.0, 0.0, 1.0],
                intensity: 0.5,
            },
        ])
        .unwrap();
        let mut asked = Vec::new();
        let c = shade_shadowed(UP, UP, &lights, &matte(), |l| {
            asked.push(l.direction);
            if l.direction == UP {
                0.0
            } else {
                2.0
            }
        });
        // The light below the surface is never asked about; the one overhead is in shadow;
        // the oblique one counts fully (factor 2 clamps to 1).
        assert_eq!(asked.len(), 2);
        let expected = 0.5 * 0.5f64.sqrt();
        assert!((f64::from(c[0]) - expected).abs() < 1e-6, "{c:?}");
    }

    #[test]
    fn bad_lights_and_materials_are_rejected() {
        let l = |direction, intensity| LightSpec {
            direction,
            intensity,
        };
        let too_many = vec![l(UP, 1.0); MAX_LIGHTS + 1];
        assert!(Lights::new(&too_many)
            .unwrap_err()
            .to_string()
            .contains("at most 8"));
        for (spec, needle) in [
            (l([0.0; 3], 1.0), "direction"),
            (l([f64::NAN, 0.0, 1.0], 1.0), "direction"),
            (l(UP, -1.0), "intensity"),
            (l(UP, f64::INFINITY), "intensity"),
        ] {
            let err = Lights::new(&[l(UP, 1.0), spec]).unwrap_err().to_string();
            assert!(err.contains(needle) && err.contains("light 1"), "{err}");
        }
        let bad = [
            (
                Material {
                    color: [1.1, 0.0, 0.0],
                    ..matte()
                },
                "color",
            ),
            (
                Material {
                    ambient: -0.1,
                    ..matte()
                },
                "ambient",
            ),
            (
                Material {
                    diffuse: f64::NAN,
                    ..matte()
                },
                "diffuse",
            ),
            (
                Material {
                    specular: f64::INFINITY,
                    ..matte()
                },
                "specular",
            ),
            (
                Material {
                    shininess: 0.5,
                    ..matte()
                },
                "shininess",
            ),
        ];
        for (m, needle) in bad {
            let err = m.validate().unwrap_err().to_string();
            assert!(err.contains(needle), "{err}");
        }
        assert!(Material::default().validate().is_ok());
        assert!(Background([0.0, 0.5, 1.0]).validate().is_ok());
        assert!(Background([0.0, 0.5, 2.0]).validate().is_err());
        assert_eq!(background_rgb8(&Background([0.0, 0.5, 1.0])), [0, 128, 255]);
    }
}
