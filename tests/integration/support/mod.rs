//! Helpers shared by several test modules.

pub mod ingest;
pub mod lattice;
pub mod nifti;
pub mod postgres;
pub mod reference_caster;
pub mod server;
