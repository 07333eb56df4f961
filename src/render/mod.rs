//! Rendering foundations that do not depend on the surface: the camera, shading,
//! antialiasing sample patterns and edge detection, and the output files.

pub mod antialias;
mod atomic;
pub mod camera;
mod error;
mod footprint;
mod hit;
mod npy;
pub mod outputs;
pub mod raycast;
pub mod shading;

pub use antialias::{Antialias, EdgeThresholds};
pub use atomic::write_atomic;
pub use camera::{Camera, CameraSpec, Projection, Ray};
pub use error::RenderError;
pub use footprint::BlockFootprint;
pub use hit::{HitFinder, SurfaceHit, TraceResult};
pub use outputs::Frame;
pub use shading::{
    shade, shade_shadowed, Background, DirectionalLight, LightSpec, Lights, Material,
};
