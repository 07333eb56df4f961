//! latticeray: ray casting of volumes sampled on BCC and FCC lattices, after Ibáñez,
//! Hamitouche and Roux, "Ray-tracing and 3D objects representation in the BCC and FCC
//! grids". The modules follow the pipeline and depend only on the ones before them:
//! `geometry` → `lattice` → `volume` → `surface` → `render` → `job` → `server`, with
//! `geometry` the vector maths every layer shares. `stress` and `bench` sit on top and
//! check and measure the whole pipeline; `memory` is the binary's allocator.

pub mod bench;
pub mod geometry;
pub mod job;
pub mod lattice;
pub mod memory;
pub mod render;
pub mod server;
pub mod stress;
pub mod surface;
pub mod volume;
