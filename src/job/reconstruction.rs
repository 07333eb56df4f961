//! `surface.reconstruction` of a scene: which continuous reconstruction of the lattice
//! samples the `gradient` estimator reads, and which of them exist on each lattice.

use serde::{Deserialize, Serialize};

use crate::lattice::LatticeKind;
use crate::volume::reconstruction::BoxFilter;

/// A reconstruction filter by its scene name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ReconstructionFilter {
    /// Every coset's tensor cubic B-spline summed, made interpolating (on CC the
    /// interpolating cubic B-spline).
    CosetBspline,
    /// BCC: the linear four-direction box spline (interpolating as it is).
    BoxBccLinear,
    /// BCC: the C2 quintic eight-direction box spline, prefiltered to interpolate.
    BoxBccQuintic,
    /// FCC: the C1 cubic six-direction box spline, prefiltered to interpolate.
    BoxFccSix,
}

impl ReconstructionFilter {
    pub const ALL: [ReconstructionFilter; 4] = [
        ReconstructionFilter::CosetBspline,
        ReconstructionFilter::BoxBccLinear,
        ReconstructionFilter::BoxBccQuintic,
        ReconstructionFilter::BoxFccSix,
    ];

    /// The name in a scene and in stats.json.
    pub fn name(self) -> &'static str {
        match self {
            ReconstructionFilter::CosetBspline => "coset_bspline",
            ReconstructionFilter::BoxBccLinear => "box_bcc_linear",
            ReconstructionFilter::BoxBccQuintic => "box_bcc_quintic",
            ReconstructionFilter::BoxFccSix => "box_fcc_six",
        }
    }

    /// The box spline behind this filter, None for the coset-sum B-spline.
    pub fn box_filter(self) -> Option<BoxFilter> {
        match self {
            ReconstructionFilter::CosetBspline => None,
            ReconstructionFilter::BoxBccLinear => Some(BoxFilter::BccLinear),
            ReconstructionFilter::BoxBccQuintic => Some(BoxFilter::BccQuintic),
            ReconstructionFilter::BoxFccSix => Some(BoxFilter::FccSix),
        }
    }

    /// Whether the filter exists on `kind`.
    pub fn fits(self, kind: LatticeKind) -> bool {
        self.box_filter().is_none_or(|b| b.lattice() == kind)
    }

    /// The filters of `kind`, default first.
    pub fn valid_for(kind: LatticeKind) -> Vec<ReconstructionFilter> {
        let default = ReconstructionFilter::default_for(kind);
        let mut v = vec![default];
        v.extend(
            ReconstructionFilter::ALL
                .into_iter()
                .filter(|f| *f != default && f.fits(kind)),
        );
        v
    }

    /// The filter a scene without `surface.reconstruction` uses on `kind`: the coset-sum
    /// B-spline, the most accurate of each lattice's filters in docs/accuracy.md (on BCC
    /// also the cheapest; on FCC `box_fcc_six` solves far faster at larger normal errors).
    pub fn default_for(_kind: LatticeKind) -> ReconstructionFilter {
        ReconstructionFilter::CosetBspline
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_lattice_has_its_default_and_box_splines_only_their_own() {
        for kind in LatticeKind::ALL {
            let valid = ReconstructionFilter::valid_for(kind);
            assert_eq!(valid[0], ReconstructionFilter::default_for(kind));
            assert!(valid.contains(&ReconstructionFilter::CosetBspline));
            for f in ReconstructionFilter::ALL {
                assert_eq!(valid.contains(&f), f.fits(kind), "{kind} {f:?}");
                let json = serde_json::to_string(&f).unwrap();
                assert_eq!(json, format!("\"{}\"", f.name()));
            }
        }
        assert_eq!(ReconstructionFilter::valid_for(LatticeKind::Cc).len(), 1);
        assert!(!ReconstructionFilter::BoxBccQuintic.fits(LatticeKind::Fcc));
    }
}
