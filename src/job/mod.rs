//! Render jobs: the scene a job renders.

pub mod scene;
