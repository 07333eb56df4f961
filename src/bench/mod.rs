//! `latticeray bench`: run time against error. A matrix of lattice × sample count ×
//! estimator × tracer × antialiasing over four synthetic signals (sphere, torus,
//! Marschner–Lobb, phantom), each cell one `job::run` with its stage times and its errors
//! against the analytic truth taken from the job's stats; written to `results.csv`,
//! `results.json` and two PNG plots, with the Pareto front and each lattice against CC.

mod analysis;
mod matrix;
mod plot;
mod record;

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;
use thiserror::Error;

use crate::job::scene::estimator_name;
use crate::job::{load_volume, run as run_job, JobError};
use crate::render::write_atomic;

pub use analysis::{compare_with_cc, error_of, pareto_front, LatticeComparison};
pub use matrix::{BenchConfig, Cell, Signal};
pub use record::{to_csv, CellResult};

#[derive(Debug, Error)]
pub enum BenchError {
    #[error("bench cell {cell}: {source}")]
    Scene { cell: String, source: JobError },
    #[error("cannot write {}: {message}", path.display())]
    Write { path: PathBuf, message: String },
    #[error("plot: {0}")]
    Plot(String),
}

/// One signal's Pareto front, fastest first.
#[derive(Debug, Clone, Serialize)]
pub struct Front {
    pub signal: String,
    pub cells: Vec<CellResult>,
}

/// Everything `results.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub config: BenchConfig,
    /// Wall time of the whole matrix, seconds.
    pub wall_s: f64,
    pub cells: Vec<CellResult>,
    pub pareto: Vec<Front>,
    pub lattices_vs_cc: Vec<LatticeComparison>,
}

impl BenchReport {
    pub fn failures(&self) -> usize {
        self.cells.iter().filter(|c| c.failure.is_some()).count()
    }
}

/// Runs every cell (reporting each to `each` with its index), analyses and writes the
/// results into `out` (created if missing). A cell whose job fails is kept as a row with
/// its failure; scenes the matrix cannot even build are an error.
pub fn run(
    config: &BenchConfig,
    out: &Path,
    each: &mut dyn FnMut(usize, usize, &CellResult),
) -> Result<BenchReport, BenchError> {
    let start = Instant::now();
    let cells = config.cells();
    let mut rows = Vec::with_capacity(cells.len());
    for (i, cell) in cells.iter().enumerate() {
        let row = run_cell(cell, config)?;
        each(i, cells.len(), &row);
        rows.push(row);
    }
    let wall_s = start.elapsed().as_secs_f64();
    let report = analyse(config.clone(), rows, wall_s);
    write_report(&report, out)?;
    Ok(report)
}

fn run_cell(cell: &Cell, config: &BenchConfig) -> Result<CellResult, BenchError> {
    let scene_error = |source: JobError| BenchError::Scene {
        cell: format!("{cell:?}"),
        source,
    };
    let scene = cell
        .scene(config)
        .map_err(|e| scene_error(JobError::Scene(e)))?;
    let input = load_volume(&scene.volume).map_err(scene_error)?;
    Ok(match run_job(&scene, &input, &|_| true) {
        Ok(output) => CellResult::new(cell, &output.stats),
        Err(e) => CellResult::failed(cell, e.to_string()),
    })
}

fn analyse(config: BenchConfig, cells: Vec<CellResult>, wall_s: f64) -> BenchReport {
    let mut pareto = Vec::new();
    let mut lattices_vs_cc = Vec::new();
    for signal in &config.signals {
        let name = signal.name();
        let mine: Vec<&CellResult> = cells.iter().filter(|r| r.signal == name).collect();
        pareto.push(Front {
            signal: name.to_string(),
            cells: pareto_front(&mine).into_iter().cloned().collect(),
        });
        for &estimator in &config.estimators {
            for lattice in &config.lattices {
                let l = lattice.to_string();
                if l != "cc" {
                    let e = estimator_name(estimator);
                    lattices_vs_cc.push(compare_with_cc(name, e, &mine, &l));
                }
            }
        }
    }
    BenchReport {
        config,
        wall_s,
        cells,
        pareto,
        lattices_vs_cc,
    }
}

fn write(path: PathBuf, bytes: &[u8]) -> Result<(), BenchError> {
    write_atomic(&path, bytes).map_err(|e| BenchError::Write {
        path: path.clone(),
        message: e.to_string(),
    })
}

/// `results.csv`, `results.json`, `error_vs_time.png`, `error_vs_samples.png`.
pub fn write_report(report: &BenchReport, out: &Path) -> Result<(), BenchError> {
    std::fs::create_dir_all(out).map_err(|e| BenchError::Write {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    write(out.join("results.csv"), to_csv(&report.cells).as_bytes())?;
    let json = serde_json::to_vec_pretty(report).map_err(|e| BenchError::Write {
        path: out.join("results.json"),
        message: e.to_string(),
    })?;
    write(out.join("results.json"), &json)?;
    let signals: Vec<&str> = report.config.signals.iter().map(|s| s.name()).collect();
    write(
        out.join("error_vs_time.png"),
        &plot::error_vs_time(&report.cells, &signals)?,
    )?;
    write(
        out.join("error_vs_samples.png"),
        &plot::error_vs_samples(&report.cells, &signals)?,
    )
}
