//! The integration tests, one module per area, in one binary so that a change to the
//! library links one test executable rather than one per file.

mod support;

mod cli;
mod examples;
mod ingest_dicom;
mod ingest_fuzz;
mod ingest_lattice;
mod ingest_metaimage;
mod ingest_nifti;
mod ingest_nrrd;
mod ingest_raw;
mod lattice_cones;
mod lattice_degenerate;
mod lattice_tracers;
mod page_browser;
mod render_accuracy;
mod render_camera_vectors;
mod render_features;
mod render_footprint;
mod render_outputs;
mod render_properties;
mod render_reference;
mod render_watertight;
mod resample_lattice;
mod resample_spline;
mod scanner_space;
mod scene_parse;
mod server_api;
mod server_connections;
mod server_ecosystem;
mod server_errors;
mod server_jobs;
mod server_limits;
mod server_openapi;
mod server_page;
mod server_ready;
mod server_restart;
mod stress_suite;
mod surface_accuracy;
mod surface_topology;
mod synthetic_fields;
mod synthetic_sampling;
mod synthetic_spec;
