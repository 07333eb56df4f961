//! The contract's pinhole and orthographic cameras: the scene's `"camera"` object and the
//! ray through any point of the image.
//!
//! Exactly as CONTRACT.md: f = normalize(target − eye), r = normalize(f × up), u = r × f.
//! A point (x, y) of the image, x ∈ [0, W) from the left and y ∈ [0, H) from the top (pixel
//! (i, j) has its centre at (i + ½, j + ½)), maps to sx = (2x/W − 1)·s·W/H and
//! sy = (1 − 2y/H)·s, with s = tan(fov/2) (perspective) or h/2 (orthographic).
//! Perspective: origin eye, direction normalize(f + sx·r + sy·u).
//! Orthographic: origin eye + sx·r + sy·u, direction f.
//! A camera given in scanner space (`"space": "scanner"`) is built there and then carried
//! into the world rigidly (`placed`), so its image is the one seen in the patient's frame.

use serde::{Deserialize, Serialize};

use crate::geometry::{add, at, cross, dot, is_finite, length, normalize, scale, sub, Affine};

use super::RenderError;

/// Field of view used when a perspective camera gives none (the contract's example).
pub const DEFAULT_FOV_DEG: f64 = 30.0;

/// How the image plane maps to rays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    #[default]
    Perspective,
    Orthographic,
}

/// The frame a camera's `eye`, `target` and `up` are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraSpace {
    /// The contract's world (index × spacing).
    #[default]
    World,
    /// The scanner's RAS space (mm) the volume's file places its samples in.
    Scanner,
}

impl CameraSpace {
    fn is_world(&self) -> bool {
        *self == CameraSpace::World
    }
}

/// The scene's `"camera"` object. `up` defaults to +z, `projection` to perspective;
/// `fov_deg` (degrees, full vertical angle, default 30) is for perspective cameras only and
/// `height` (world units, required) for orthographic ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub eye: [f64; 3],
    pub target: [f64; 3],
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    #[serde(default)]
    pub projection: Projection,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fov_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
    #[serde(default, skip_serializing_if = "CameraSpace::is_world")]
    pub space: CameraSpace,
}

fn default_up() -> [f64; 3] {
    [0.0, 0.0, 1.0]
}

/// A ray: origin and unit direction, world coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    pub origin: [f64; 3],
    pub direction: [f64; 3],
}

impl Ray {
    /// The point at distance `t` along the ray.
    pub fn at(&self, t: f64) -> [f64; 3] {
        at(self.origin, self.direction, t)
    }
}

/// A validated camera for a W×H image.
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    eye: [f64; 3],
    forward: [f64; 3],
    right: [f64; 3],
    up: [f64; 3],
    projection: Projection,
    /// tan(fov/2) for perspective, h/2 for orthographic: sy at the top edge.
    half_extent: f64,
    width: u32,
    height: u32,
}

impl Camera {
    pub fn new(spec: &CameraSpec, width: u32, height: u32) -> Result<Self, RenderError> {
        if width == 0 || height == 0 {
            return Err(RenderError::EmptyImage { width, height });
        }
        check_finite("eye", spec.eye)?;
        check_finite("target", spec.target)?;
        check_finite("up", spec.up)?;
        let forward = normalize(sub(spec.target, spec.eye)).ok_or(if spec.eye == spec.target {
            RenderError::EyeIsTarget(spec.eye)
        } else {
            RenderError::EyeTooFar {
                eye: spec.eye,
                target: spec.target,
            }
        })?;
        let up_parallel = RenderError::UpParallelToView {
            up: spec.up,
            forward,
        };
        // Reject an up vector within ~1e-9 rad of the view direction relative to its own
        // length: the basis would be dominated by rounding.
        let side = cross(forward, spec.up);
        let up_len = length(spec.up);
        if up_len == 0.0 || length(side) <= 1e-9 * up_len {
            return Err(up_parallel);
        }
        let right = normalize(side).ok_or(up_parallel)?;
        let up = cross(right, forward);
        let half_extent = match spec.projection {
            Projection::Perspective => {
                if spec.height.is_some() {
                    return Err(RenderError::FieldNeedsProjection {
                        field: "height",
                        projection: "orthographic",
                    });
                }
                let fov = spec.fov_deg.unwrap_or(DEFAULT_FOV_DEG);
                if !fov.is_finite() {
                    return Err(RenderError::NonFinite {
                        field: "fov_deg",
                        value: fov.to_string(),
                    });
                }
                if !(fov > 0.0 && fov < 180.0) {
                    return Err(RenderError::FovOutOfRange(fov));
                }
                (fov.to_radians() / 2.0).tan()
            }
            Projection::Orthographic => {
                if spec.fov_deg.is_some() {
                    return Err(RenderError::FieldNeedsProjection {
                        field: "fov_deg",
                        projection: "perspective",
                    });
                }
                let h = spec.height.ok_or(RenderError::MissingHeight)?;
                if !h.is_finite() {
                    return Err(RenderError::NonFinite {
                        field: "height",
                        value: h.to_string(),
                    });
                }
                if h <= 0.0 {
                    return Err(RenderError::NonPositiveHeight(h));
                }
                h / 2.0
            }
        };
        Ok(Camera {
            eye: spec.eye,
            forward,
            right,
            up,
            projection: spec.projection,
            half_extent,
            width,
            height,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn eye(&self) -> [f64; 3] {
        self.eye
    }

    /// f: unit view direction.
    pub fn forward(&self) -> [f64; 3] {
        self.forward
    }

    /// r: unit vector to the right of the image.
    pub fn right(&self) -> [f64; 3] {
        self.right
    }

    /// u: unit vector to the top of the image (orthogonal to f and r).
    pub fn up(&self) -> [f64; 3] {
        self.up
    }

    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// This camera carried by a rigid map (rotation, reflection, translation) from the
    /// frame it was given in to the world. A reflection turns the basis left-handed in the
    /// world, which is what keeps the image unmirrored.
    pub fn placed(&self, to_world: &Affine) -> Camera {
        Camera {
            eye: to_world.apply_point(self.eye),
            forward: to_world.apply_vector(self.forward),
            right: to_world.apply_vector(self.right),
            up: to_world.apply_vector(self.up),
            ..*self
        }
    }

    /// The ray through the centre of pixel (i, j), i from the left, j from the top.
    pub fn pixel_ray(&self, i: u32, j: u32) -> Ray {
        self.ray_at(f64::from(i) + 0.5, f64::from(j) + 0.5)
    }

    /// The ray through image point (x, y), x ∈ [0, W) from the left, y ∈ [0, H) from the top
    /// (sub-pixel positions for antialiasing; points outside extrapolate the same plane).
    pub fn ray_at(&self, x: f64, y: f64) -> Ray {
        let w = f64::from(self.width);
        let h = f64::from(self.height);
        let sx = (2.0 * x / w - 1.0) * self.half_extent * w / h;
        let sy = (1.0 - 2.0 * y / h) * self.half_extent;
        let offset = add(scale(self.right, sx), scale(self.up, sy));
        match self.projection {
            Projection::Perspective => Ray {
                origin: self.eye,
                // f + offset is never zero: offset ⟂ f and |f| = 1.
                direction: normalize(add(self.forward, offset)).unwrap_or(self.forward),
            },
            Projection::Orthographic => Ray {
                origin: add(self.eye, offset),
                direction: self.forward,
            },
        }
    }
}

impl Camera {
    /// A rectangle of the image (as `ray_at` takes x and y) holding the image of the
    /// axis-aligned box [lo, hi], and the range of ray parameter at which the camera's
    /// rays can meet the box. The rectangle is the image of the box's circumscribed ball
    /// (one projection instead of eight corners'); the range is the box's own. None for
    /// perspective when the ball is not wholly in front of the eye.
    pub fn project_box(&self, lo: [f64; 3], hi: [f64; 3]) -> Option<BoxImage> {
        let centre = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
        let half = [0, 1, 2].map(|a| (hi[a] - lo[a]) / 2.0);
        let radius = length(half);
        let rel = sub(centre, self.eye);
        let (cr, cu, cf) = (
            dot(rel, self.right),
            dot(rel, self.up),
            dot(rel, self.forward),
        );
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        // Image pixels per unit of sx and of sy (see `ray_at`).
        let per_unit = h / (2.0 * self.half_extent);
        let (sx, sy, ex, ey, t0, t1) = match self.projection {
            Projection::Perspective => {
                if cf.partial_cmp(&radius) != Some(std::cmp::Ordering::Greater) {
                    return None;
                }
                // A point c + δ, |δ| ≤ R, has sx − cr/cf = (cf·δr − cr·δf) / (cf·(cf + δf)),
                // whose numerator is at most R·√(cf² + cr²) (Cauchy–Schwarz) and whose
                // denominator is at least cf·(cf − R).
                let den = cf * (cf - radius);
                // The nearest point of the box, which need not be a corner, and the
                // farthest, which is one.
                let gap = [0, 1, 2].map(|a| (rel[a].abs() - half[a]).max(0.0));
                let reach = [0, 1, 2].map(|a| rel[a].abs() + half[a]);
                (
                    cr / cf,
                    cu / cf,
                    radius * (cf * cf + cr * cr).sqrt() / den,
                    radius * (cf * cf + cu * cu).sqrt() / den,
                    length(gap),
                    length(reach),
                )
            }
            Projection::Orthographic => {
                // The ray parameter is the depth along f: over the box, cf ± Σ half·|f|.
                let f = self.forward;
                let spread = half[0] * f[0].abs() + half[1] * f[1].abs() + half[2] * f[2].abs();
                (cr, cu, radius, radius, cf - spread, cf + spread)
            }
        };
        let (x, y) = (w / 2.0 + sx * per_unit, h / 2.0 - sy * per_unit);
        Some(BoxImage {
            x: (x - ex * per_unit, x + ex * per_unit),
            y: (y - ey * per_unit, y + ey * per_unit),
            t: (t0, t1),
        })
    }
}

/// Where a box appears to a camera (`Camera::project_box`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxImage {
    /// Image x range, as `Camera::ray_at` takes it.
    pub x: (f64, f64),
    pub y: (f64, f64),
    /// Ray parameter range in which the camera's rays can meet the box.
    pub t: (f64, f64),
}

fn check_finite(field: &'static str, v: [f64; 3]) -> Result<(), RenderError> {
    if is_finite(v) {
        Ok(())
    } else {
        Err(RenderError::NonFinite {
            field,
            value: format!("{v:?}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> CameraSpec {
        CameraSpec {
            eye: [0.0, -10.0, 0.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 0.0, 1.0],
            projection: Projection::Perspective,
            fov_deg: Some(90.0),
            height: None,
            space: CameraSpace::World,
        }
    }

    #[test]
    fn basis_is_orthonormal_and_right_handed() {
        let mut s = spec();
        s.up = [0.3, 0.2, 2.0];
        let c = Camera::new(&s, 4, 3).unwrap();
        for v in [c.forward(), c.right(), c.up()] {
            assert!((length(v) - 1.0).abs() < 1e-12);
        }
        assert!(dot(c.forward(), c.right()).abs() < 1e-12);
        assert!(dot(c.forward(), c.up()).abs() < 1e-12);
        assert!(dot(c.right(), c.up()).abs() < 1e-12);
        // r × u = −f for the contract's u = r × f.
        let ru = cross(c.right(), c.up());
        assert!(length(add(ru, c.forward())) < 1e-12);
    }

    #[test]
    fn image_corners_span_the_field_of_view() {
        // fov 90°: the top edge of the image is at 45° above the view direction.
        let c = Camera::new(&spec(), 2, 2).unwrap();
        let top = c.ray_at(1.0, 0.0).direction;
        assert!((dot(top, c.forward()) - (0.5f64).sqrt()).abs() < 1e-12);
        assert!(dot(top, c.up()) > 0.0);
        let left = c.ray_at(0.0, 1.0).direction;
        assert!(dot(left, c.right()) < 0.0);
        assert_eq!(c.pixel_ray(0, 0), c.ray_at(0.5, 0.5));
    }

    #[test]
    fn orthographic_rays_are_parallel_and_offset() {
        let mut s = spec();
        s.projection = Projection::Orthographic;
        s.fov_deg = None;
        s.height = Some(4.0);
        let c = Camera::new(&s, 2, 2).unwrap();
        let corner = c.ray_at(0.0, 0.0);
        assert_eq!(corner.direction, c.forward());
        // Top-left corner: 2 left and 2 up of the eye.
        let expected = [-2.0, -10.0, 2.0];
        assert!(length(sub(corner.origin, expected)) < 1e-12);
    }

    #[test]
    fn bad_cameras_are_rejected() {
        let cases: Vec<(CameraSpec, &str)> = vec![
            (
                CameraSpec {
                    up: [0.0, 2.0, 0.0],
                    ..spec()
                },
                "parallel",
            ),
            (
                CameraSpec {
                    up: [0.0, 0.0, 0.0],
                    ..spec()
                },
                "parallel",
            ),
            (
                CameraSpec {
                    target: [0.0, -10.0, 0.0],
                    ..spec()
                },
                "same point",
            ),
            (
                CameraSpec {
                    fov_deg: Some(0.0),
                    ..spec()
                },
                "(0, 180)",
            ),
            (
                CameraSpec {
                    fov_deg: Some(180.0),
                    ..spec()
                },
                "(0, 180)",
            ),
            (
                CameraSpec {
                    fov_deg: Some(-5.0),
                    ..spec()
                },
                "(0, 180)",
            ),
            (
                CameraSpec {
                    fov_deg: Some(f64::NAN),
                    ..spec()
                },
                "fov_deg must be finite",
            ),
            (
                CameraSpec {
                    eye: [f64::NAN, 0.0, 0.0],
                    ..spec()
                },
                "eye must be finite",
            ),
            (
                CameraSpec {
                    target: [0.0, f64::INFINITY, 0.0],
                    ..spec()
                },
                "target must be finite",
            ),
            (
                CameraSpec {
                    up: [0.0, 0.0, f64::NAN],
                    ..spec()
                },
                "up must be finite",
            ),
            (
                CameraSpec {
                    height: Some(3.0),
                    ..spec()
                },
                "\"height\" is only allowed",
            ),
            (
                CameraSpec {
                    projection: Projection::Orthographic,
                    ..spec()
                },
                "\"fov_deg\" is only allowed",
            ),
            (
                CameraSpec {
                    projection: Projection::Orthographic,
                    fov_deg: None,
                    ..spec()
                },
                "needs \"height\"",
            ),
            (
                CameraSpec {
                    projection: Projection::Orthographic,
                    fov_deg: None,
                    height: Some(0.0),
                    ..spec()
                },
                "must be positive",
            ),
            (
                CameraSpec {
                    projection: Projection::Orthographic,
                    fov_deg: None,
                    height: Some(-1.0),
                    ..spec()
                },
                "must be positive",
            ),
        ];
        for (s, needle) in cases {
            let err = Camera::new(&s, 8, 8).unwrap_err().to_string();
            assert!(err.contains(needle), "{s:?}: '{err}' lacks '{needle}'");
        }
        let err = Camera::new(&spec(), 0, 8).unwrap_err().to_string();
        assert!(err.contains("at least 1×1"), "{err}");
        assert!(Camera::new(&spec(), 8, 0).is_err());
    }

    #[test]
    fn nearly_parallel_up_still_works() {
        // 1e-6 rad off the view direction is still a valid basis.
        let s = CameraSpec {
            up: [0.0, 1.0, 1e-6],
            ..spec()
        };
        let c = Camera::new(&s, 4, 4).unwrap();
        assert!((length(c.up()) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn a_box_is_seen_only_inside_its_image_rectangle() {
        let ortho = CameraSpec {
            projection: Projection::Orthographic,
            fov_deg: None,
            height: Some(7.0),
            ..spec()
        };
        let (w, h) = (40u32, 30u32);
        let boxes = [
            ([0.2, -0.3, 0.0], [0.8, 0.3, 0.5]),
            ([1.5, 2.0, -2.5], [2.7, 3.1, -1.2]),
        ];
        for s in [spec(), ortho] {
            let c = Camera::new(&s, w, h).unwrap();
            for (lo, hi) in boxes {
                let img = c.project_box(lo, hi).unwrap();
                let mut seen = 0;
                for k in 0..(8 * w * 8 * h) {
                    let (x, y) = (
                        (k % (8 * w)) as f64 / 8.0 + 0.01,
                        (k / (8 * w)) as f64 / 8.0 + 0.01,
                    );
                    let ray = c.ray_at(x, y);
                    let Some((t0, t1)) =
                        crate::lattice::clip_ray_to_box(ray.origin, ray.direction, lo, hi, 0.0)
                    else {
                        continue;
                    };
                    seen += 1;
                    assert!(img.x.0 <= x && x <= img.x.1, "{s:?} x {x} {img:?}");
                    assert!(img.y.0 <= y && y <= img.y.1, "{s:?} y {y} {img:?}");
                    assert!(
                        img.t.0 <= t0 + 1e-9 && t1 <= img.t.1 + 1e-9,
                        "{t0} {t1} {img:?}"
                    );
                }
                assert!(seen > 10, "{s:?}: the box is in view");
            }
        }
        // A box reaching behind a perspective eye has no bounded image.
        let c = Camera::new(&spec(), 8, 8).unwrap();
        assert!(c
            .project_box([-1.0, -10.5, -1.0], [1.0, -9.5, 1.0])
            .is_none());
    }
}
