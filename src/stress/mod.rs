//! The stress suite (`latticeray stress`, and the stress tests of the test suite): scenes
//! at the edges of what a job accepts — rays along every face normal, cone vector and cone
//! boundary, grazing rays, eyes on lattice points, Voronoi faces, edges and vertices,
//! inside the object, inside the box and far away, degenerate and extreme volumes, the
//! smallest and largest images, fovs near 0° and 180°. Every case runs through `job::run`
//! and either renders sanely ([`check_output`]: no NaN or infinity, steps under
//! [`step_bound`], hits and errors within its [`Tolerance`]) or fails with a one-line
//! error naming the problem; a panic is a failure. Known limitations stay in the suite
//! with their hits unbounded and say so in their names.
//!
//! A cubic volume with an axis of one sample has a box of zero thickness: it is accepted,
//! resampled like any other, and renders an empty frame (no ray can cross that box).

mod camera;
mod cases;
mod check;
mod eyes;
mod rays;
mod volumes;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use crate::job::truth::FrameErrors;

pub use cases::{Expect, StressCase};
pub use check::{check_output, step_bound, Hits, Tolerance};

/// Which cases to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Suite {
    /// The CI suite (well under a minute).
    Test,
    /// Also the largest allowed image (MAX_IMAGE_SIDE², the one slow case).
    Full,
}

/// The cases of a group ("rays", "eyes", "volumes", "camera"), or all of them.
pub fn cases(suite: Suite, group: Option<&str>) -> Vec<StressCase> {
    let mut all = Vec::new();
    all.extend(rays::cases());
    all.extend(eyes::cases());
    all.extend(volumes::cases());
    all.extend(camera::cases(suite));
    all.retain(|c| group.is_none_or(|g| c.group == g));
    all
}

/// One case's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub group: &'static str,
    pub name: String,
    /// None: passed.
    pub problem: Option<String>,
    /// A passed render's errors against the analytic truth, where it has one.
    pub errors: Option<FrameErrors>,
    pub ms: f64,
}

/// Runs a case; a panic is caught and reported as its problem.
pub fn run_case(case: &StressCase) -> Outcome {
    let t = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| case.run()));
    let (problem, errors) = match result {
        Ok(Ok(errors)) => (None, errors),
        Ok(Err(p)) => (Some(p), None),
        Err(panic) => (
            Some(format!(
                "panicked: {}",
                panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| panic.downcast_ref::<&str>().copied())
                    .unwrap_or("(no message)")
            )),
            None,
        ),
    };
    Outcome {
        group: case.group,
        name: case.name.clone(),
        problem,
        errors,
        ms: t.elapsed().as_secs_f64() * 1e3,
    }
}

/// Runs every case in order, reporting each to `each`.
pub fn run_all(cases: &[StressCase], each: &mut dyn FnMut(&Outcome)) -> Vec<Outcome> {
    cases
        .iter()
        .map(|c| {
            let o = run_case(c);
            each(&o);
            o
        })
        .collect()
}
