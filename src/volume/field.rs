/// A continuous scalar field in world coordinates: what the `gradient` surface estimator
/// evaluates between lattice points (the B-spline of an input volume, or an analytic field).
pub trait ScalarField: Send + Sync {
    /// The value and its gradient (world units) at world position x.
    fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]);

    fn value(&self, x: [f64; 3]) -> f64 {
        self.value_gradient(x).0
    }

    /// Bytes the field holds (coefficients); 0 for a field given by a formula.
    fn bytes(&self) -> usize {
        0
    }

    /// The field as a piecewise polynomial on a grid of cells, whose values can be bounded
    /// per cell (`CellBounded`); None when it is not one.
    fn cell_bounded(&self) -> Option<&dyn CellBounded> {
        None
    }
}

/// A field that is one polynomial on each cell of a grid, with a cheap bound of its values
/// per cell: where the bound lies below a level, no evaluation there can reach it.
pub trait CellBounded: Send + Sync {
    /// Cells per axis.
    fn cells(&self) -> [usize; 3];

    /// The cell of world position x (each coordinate below `cells()` on its axis): the
    /// cell whose polynomial `ScalarField::value` evaluates there.
    fn cell_of(&self, x: [f64; 3]) -> [usize; 3];

    /// An upper bound of every value `ScalarField::value` returns in `cell`.
    fn cell_ceiling(&self, cell: [usize; 3]) -> f64;
}

/// An analytic synthetic field seen as a `ScalarField`.
pub struct AnalyticScalarField<'a>(pub &'a dyn super::synthetic::AnalyticField);

impl ScalarField for AnalyticScalarField<'_> {
    fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        (self.0.value(x), self.0.gradient(x))
    }

    fn value(&self, x: [f64; 3]) -> f64 {
        self.0.value(x)
    }
}

impl ScalarField for super::bspline::BSpline {
    fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        self.value_and_gradient(x)
    }

    fn value(&self, x: [f64; 3]) -> f64 {
        super::bspline::BSpline::value(self, x)
    }

    fn bytes(&self) -> usize {
        super::bspline::BSpline::bytes(self)
    }

    fn cell_bounded(&self) -> Option<&dyn CellBounded> {
        Some(self)
    }
}

impl CellBounded for super::bspline::BSpline {
    fn cells(&self) -> [usize; 3] {
        super::bspline::BSpline::cells(self)
    }

    #[inline]
    fn cell_of(&self, x: [f64; 3]) -> [usize; 3] {
        super::bspline::BSpline::cell_of(self, x)
    }

    fn cell_ceiling(&self, cell: [usize; 3]) -> f64 {
        super::bspline::BSpline::cell_ceiling(self, cell)
    }
}

impl ScalarField for super::reconstruction::LatticeSpline {
    fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        self.value_and_gradient(x)
    }

    fn value(&self, x: [f64; 3]) -> f64 {
        super::reconstruction::LatticeSpline::value(self, x)
    }

    fn bytes(&self) -> usize {
        super::reconstruction::LatticeSpline::bytes(self)
    }
}

impl ScalarField for super::reconstruction::BoxSpline {
    fn value_gradient(&self, x: [f64; 3]) -> (f64, [f64; 3]) {
        self.value_and_gradient(x)
    }

    fn value(&self, x: [f64; 3]) -> f64 {
        super::reconstruction::BoxSpline::value(self, x)
    }

    fn bytes(&self) -> usize {
        super::reconstruction::BoxSpline::bytes(self)
    }
}
