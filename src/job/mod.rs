//! Render jobs: the scene a job renders, its input volume, its stages, the driver that
//! runs them and the stats it reports. The command line and the server both run jobs
//! through the driver.

pub mod driver;
mod error;
pub mod files;
pub mod input;
pub mod pipeline;
pub mod reconstruction;
pub mod scene;
pub mod stats;
pub mod truth;
pub mod views;

pub use driver::{run, run_loaded, JobOutput, Progress};
pub use error::JobError;
pub use input::{load_volume, VolumeInput};
pub use scene::Scene;
