//! Render jobs: the scene a job renders, its input volume, the pipeline that runs it and
//! the stats it reports. The command line and the server both go through here.

mod error;
pub mod input;
pub mod pipeline;
pub mod scene;
pub mod stats;
pub mod truth;

pub use error::JobError;
pub use input::{load_volume, VolumeInput};
pub use pipeline::{run, JobOutput};
pub use scene::Scene;
