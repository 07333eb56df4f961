//! The synthetic volume description of CONTRACT.md:
//! `{"kind": "sphere" | "torus" | "marschner_lobb" | "phantom", "size": [nx, ny, nz], …}`.
//!
//! Parameters and defaults (m = the smallest of n − 1 over the axes):
//! - sphere: `radius` (m/3), `center` (the box centre (n − 1)/2);
//! - torus: `major_radius` (m/4), `minor_radius` (m/10), `center` (box centre), axis z;
//! - marschner_lobb: `alpha` (0.25), `fm` (6);
//! - phantom: no parameters.
//!
//! Unknown fields are errors naming the field. Serialising writes every parameter,
//! defaults filled in.

use serde::{Deserialize, Serialize};

use super::{AnalyticField, MarschnerLobb, Phantom, Sphere, Torus};
use crate::volume::VolumeError;

/// At most this many samples in the cubic grid of `size` (1 GiB of f32).
pub const MAX_SAMPLES: usize = 1 << 28;

/// A validated synthetic volume: its cubic grid size and its shape with every parameter
/// resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SpecJson", into = "SpecJson")]
pub struct SyntheticSpec {
    size: [usize; 3],
    shape: Shape,
}

/// The field of a synthetic volume, parameters in world units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Sphere {
        radius: f64,
        center: [f64; 3],
    },
    Torus {
        major_radius: f64,
        minor_radius: f64,
        center: [f64; 3],
    },
    MarschnerLobb {
        alpha: f64,
        fm: f64,
    },
    Phantom,
}

impl Shape {
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Sphere { .. } => "sphere",
            Shape::Torus { .. } => "torus",
            Shape::MarschnerLobb { .. } => "marschner_lobb",
            Shape::Phantom => "phantom",
        }
    }
}

impl SyntheticSpec {
    /// Validates size and parameters.
    pub fn new(size: [usize; 3], shape: Shape) -> Result<Self, VolumeError> {
        let kind = shape.kind();
        let bad = |field, expected: &str, got: String| VolumeError::SyntheticParam {
            kind,
            field,
            expected: expected.to_string(),
            got,
        };
        let total = size.iter().try_fold(1usize, |acc, &n| acc.checked_mul(n));
        if size.iter().any(|&n| n < 2) || total.is_none_or(|t| t > MAX_SAMPLES) {
            return Err(bad(
                "size",
                &format!("three integers ≥ 2 with at most {MAX_SAMPLES} samples in all"),
                format!("{size:?}"),
            ));
        }
        let positive = |field, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, "a finite number > 0", v.to_string()))
            }
        };
        let point = |c: [f64; 3]| {
            if c.iter().all(|v| v.is_finite()) {
                Ok(())
            } else {
                Err(bad("center", "three finite numbers", format!("{c:?}")))
            }
        };
        match shape {
            Shape::Sphere { radius, center } => {
                positive("radius", radius)?;
                point(center)?;
            }
            Shape::Torus {
                major_radius,
                minor_radius,
                center,
            } => {
                positive("major_radius", major_radius)?;
                positive("minor_radius", minor_radius)?;
                point(center)?;
            }
            Shape::MarschnerLobb { alpha, fm } => {
                if !(alpha.is_finite() && alpha >= 0.0) {
                    return Err(bad("alpha", "a finite number ≥ 0", alpha.to_string()));
                }
                // The ray test steps 1/16 of a ripple: bounded fm keeps it bounded.
                if !(0.0..=100.0).contains(&fm) {
                    return Err(bad("fm", "a number in [0, 100]", fm.to_string()));
                }
            }
            Shape::Phantom => {}
        }
        Ok(SyntheticSpec { size, shape })
    }

    /// Parses and validates a JSON description.
    pub fn from_json(text: &str) -> Result<Self, VolumeError> {
        serde_json::from_str(text).map_err(|e| VolumeError::SyntheticJson(e.to_string()))
    }

    pub fn size(&self) -> [usize; 3] {
        self.size
    }

    pub fn shape(&self) -> &Shape {
        &self.shape
    }

    /// Samples of the cubic grid of `size`.
    pub fn sample_count(&self) -> usize {
        self.size.iter().product()
    }

    /// The world box [0, n − 1] per axis.
    pub fn world_max(&self) -> [f64; 3] {
        world_max(self.size)
    }

    /// The analytic field.
    pub fn field(&self) -> Box<dyn AnalyticField> {
        let world_max = self.world_max();
        match self.shape {
            Shape::Sphere { radius, center } => Box::new(Sphere {
                radius,
                center,
                world_max,
            }),
            Shape::Torus {
                major_radius,
                minor_radius,
                center,
            } => Box::new(Torus {
                major_radius,
                minor_radius,
                center,
                world_max,
            }),
            Shape::MarschnerLobb { alpha, fm } => Box::new(MarschnerLobb {
                alpha,
                fm,
                world_max,
            }),
            Shape::Phantom => Box::new(Phantom::new(world_max)),
        }
    }

    /// The field's usual iso-value.
    pub fn iso(&self) -> f64 {
        self.field().iso()
    }
}

fn world_max(size: [usize; 3]) -> [f64; 3] {
    size.map(|n| n.saturating_sub(1) as f64)
}

/// The box centre (n − 1)/2 and m = the smallest extent n − 1.
fn centre_and_extent(size: [usize; 3]) -> ([f64; 3], f64) {
    let w = world_max(size);
    (
        w.map(|v| v / 2.0),
        w.iter().fold(f64::INFINITY, |m, &v| m.min(v)),
    )
}

/// The JSON form: every parameter optional (None = default).
#[derive(Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum SpecJson {
    Sphere {
        size: [usize; 3],
        radius: Option<f64>,
        center: Option<[f64; 3]>,
    },
    Torus {
        size: [usize; 3],
        major_radius: Option<f64>,
        minor_radius: Option<f64>,
        center: Option<[f64; 3]>,
    },
    MarschnerLobb {
        size: [usize; 3],
        alpha: Option<f64>,
        fm: Option<f64>,
    },
    Phantom {
        size: [usize; 3],
    },
}

impl TryFrom<SpecJson> for SyntheticSpec {
    type Error = VolumeError;

    fn try_from(json: SpecJson) -> Result<Self, VolumeError> {
        let (size, shape) = match json {
            SpecJson::Sphere {
                size,
                radius,
                center,
            } => {
                let (c, m) = centre_and_extent(size);
                let shape = Shape::Sphere {
                    radius: radius.unwrap_or(m / 3.0),
                    center: center.unwrap_or(c),
                };
                (size, shape)
            }
            SpecJson::Torus {
                size,
                major_radius,
                minor_radius,
                center,
            } => {
                let (c, m) = centre_and_extent(size);
                let shape = Shape::Torus {
                    major_radius: major_radius.unwrap_or(m / 4.0),
                    minor_radius: minor_radius.unwrap_or(m / 10.0),
                    center: center.unwrap_or(c),
                };
                (size, shape)
            }
            SpecJson::MarschnerLobb { size, alpha, fm } => {
                let shape = Shape::MarschnerLobb {
                    alpha: alpha.unwrap_or(0.25),
                    fm: fm.unwrap_or(6.0),
                };
                (size, shape)
            }
            SpecJson::Phantom { size } => (size, Shape::Phantom),
        };
        SyntheticSpec::new(size, shape)
    }
}

impl From<SyntheticSpec> for SpecJson {
    fn from(spec: SyntheticSpec) -> Self {
        let size = spec.size;
        match spec.shape {
            Shape::Sphere { radius, center } => SpecJson::Sphere {
                size,
                radius: Some(radius),
                center: Some(center),
            },
            Shape::Torus {
                major_radius,
                minor_radius,
                center,
            } => SpecJson::Torus {
                size,
                major_radius: Some(major_radius),
                minor_radius: Some(minor_radius),
                center: Some(center),
            },
            Shape::MarschnerLobb { alpha, fm } => SpecJson::MarschnerLobb {
                size,
                alpha: Some(alpha),
                fm: Some(fm),
            },
            Shape::Phantom => SpecJson::Phantom { size },
        }
    }
}
