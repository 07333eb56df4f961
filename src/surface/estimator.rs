use serde::{Deserialize, Serialize};

use crate::volume::ScalarField;

use super::moments::MomentOperator;

/// How the coefficients are estimated (`surface.estimator` in a scene).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// The paper's method: a moment-based edge operator over a ball of lattice samples.
    Moments,
    /// (value − iso)/|∇value| of the continuous field, refined by one Newton step.
    #[default]
    Gradient,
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
