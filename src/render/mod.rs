//! Rendering a surface into a frame: the camera and its rays, the frame's tiles and
//! sample patterns (`raycast`, `antialias`), the occupied blocks' screen footprint,
//! shading, and the output files. Each ray's hit is the surface's own query
//! (`surface::HitFinder`); render decides which rays to ask and what to do with the
//! answers. Depends on `surface` and the layers below it.

pub mod animation;
pub mod antialias;
mod atomic;
pub mod camera;
mod error;
mod footprint;
mod npy;
pub mod outputs;
pub mod raycast;
pub mod shading;

pub use antialias::{Antialias, EdgeThresholds};
pub use atomic::write_atomic;
pub use camera::{Camera, CameraSpace, CameraSpec, Projection, Ray};
pub use error::RenderError;
pub use footprint::BlockFootprint;
pub use outputs::Frame;
pub use shading::{
    shade, shade_shadowed, Background, DirectionalLight, LightSpec, Lights, Material,
};
