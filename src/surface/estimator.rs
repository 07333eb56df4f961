//! Which estimator gives each band cell its signed distance, and what it reads.

use serde::{Deserialize, Serialize};

use crate::volume::ScalarField;

use super::moments::MomentOperator;

/// How the coefficients are estimated (`surface.estimator` in a scene).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// The paper's method: a moment-based edge operator over a ball of lattice samples.
    Moments,
    /// The distance along the gradient line of the continuous field: (value − iso)/|∇value|
    /// refined by Newton steps safeguarded by bisection (`gradient::estimate`).
    #[default]
    Gradient,
    /// A synthetic volume's analytic field in place of the samples' reconstruction: a
    /// diagnostic of the representation, never a default.
    Analytic,
}

/// What an estimator reads: the moment operator reads lattice samples only; the gradient
/// estimator evaluates a continuous field (the B-spline of the input, or an analytic one).
pub enum EstimatorSource<'a> {
    Moments(&'a MomentOperator),
    Gradient(&'a dyn ScalarField),
}

/// One cell's estimate: the signed distance from its centre to the boundary (world units,
/// positive inside) and the outward unit normal there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub distance: f64,
    pub normal: [f64; 3],
}
