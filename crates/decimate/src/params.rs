//! [`Params`]: what the decimator aims for and which guards it applies.

use serde::{Deserialize, Serialize};

use crate::Error;

/// Decimation parameters. Deserialisable from the pipeline's TOML (unknown keys are an error);
/// every field has a default, so a table only needs the target.
///
/// Decimation stops at whichever target is reached first: `target_faces`, `target_ratio` or
/// (when the cheapest remaining collapse would exceed it) `max_error_rel`. At least one must
/// be set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// Stop once the mesh has at most this many faces. Any count; default `None`.
    pub target_faces: Option<usize>,
    /// Stop once the mesh has at most this fraction of the input's faces, in `[0, 1]`;
    /// default `None`.
    pub target_ratio: Option<f64>,
    /// Refuse every collapse whose error exceeds this, as a distance relative to the
    /// bounding-box diagonal (the error is the root of the area-weighted mean squared
    /// distance from the new position to the planes accumulated in its quadric, \[GH97\]'s
    /// `Delta(v)` divided by the quadric's total weight). `> 0`; default `None`.
    pub max_error_rel: Option<f64>,
    /// Keep boundary vertices exactly where they are: no boundary edge collapses, and an
    /// interior vertex collapses onto a boundary vertex at the boundary vertex's position.
    /// Default `false` (boundaries are kept in shape by the penalty quadrics instead).
    pub lock_boundary: bool,
    /// Weight of the boundary penalty quadric of each boundary edge, as a multiple of the
    /// edge's squared length (so that it scales like the area weights of the face quadrics).
    /// The plane goes through the edge, perpendicular to its face [GH97, section 6.1].
    /// `>= 0`; default `2.0`: about five times the weight of an equilateral face on the edge,
    /// enough that borders (the bunny's holes) keep their outline without freezing them.
    pub boundary_weight: f64,
    /// Place the merged vertex at the quadric's minimiser when the system is well conditioned
    /// (otherwise at the best of the two endpoints and the midpoint). Default `true` (as
    /// \[GH97\] and MeshLab's `OptimalPlacement`).
    pub optimal_placement: bool,
    /// Refuse a collapse when a surviving face's normal would turn by more than this angle,
    /// in degrees, `(0, 180]`. Default `60`: a fold-over turns a normal by 180 degrees and
    /// the start of one by more than 90; 60 also refuses the near-folds that become
    /// self-intersections a few collapses later, while leaving gentle curvature alone.
    pub max_normal_turn_deg: f64,
    /// Refuse a collapse when a surviving face's shape quality `4 sqrt(3) area / (sum of
    /// squared edge lengths)` (1 for an equilateral triangle, 0 for a degenerate one) would
    /// drop below this *and* below its quality before the collapse. `[0, 1)`; default `0.1`
    /// (a right triangle with legs 1:9 has quality 0.18, a 1:30 needle 0.06): it refuses
    /// needles, in the spirit of meshoptimizer's degenerate-triangle test, and at 1% of the
    /// faces it lowered the maximum Hausdorff distance on rocker-arm (2.9% -> 2.0% of the
    /// diagonal) and the bunny (1.5% -> 0.93%) at a cost of under 5% in the mean, versus 0.02.
    pub min_quality: f64,
    /// After the last collapse, fit the surviving vertices to the input surface [Hoppe et al.
    /// 1993] (the `polish` module): the quadric places each vertex where its distance to the
    /// accumulated planes is least, the fit moves it to bring the coarse *faces* closest to
    /// the input, which is what the Hausdorff distance measures. Default `true`: on the shared
    /// meshes at 2 % of the faces it lowers the mean distance from the input to the coarse
    /// surface by 20-35 % for 1-2 % of the time on the million-face scan.
    ///
    /// The fitted position goes into each vertex's last collapse record, so replaying the
    /// history still gives the coarse mesh exactly. The guards (normal turn, slivers) were
    /// checked on the quadric positions; the fit turns no coarse face by more than 20 degrees
    /// from them and makes no new sliver, but a level of detail between a vertex's last
    /// collapse and the end sees its fitted position beside its neighbours' earlier ones,
    /// which the guards did not check. With `false` every level meets them exactly.
    pub polish: bool,
    /// Collapse in the exact greedy order of \[GH97\] everywhere: always the cheapest edge of
    /// the whole mesh. Default `false`: a mesh of 2^17 vertices or more is first decimated
    /// in local rounds, cell by cell, each round up to a cost threshold, down to eight times
    /// the face target, and only the rest from the one global queue (see the `decimate`
    /// module). Greedy order is random in space and a large mesh's data do not fit in the
    /// caches; the rounds keep each collapse's data in cache, at the same Hausdorff means
    /// (see `docs/decimation.md`).
    pub exact_greedy: bool,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            target_faces: None,
            target_ratio: None,
            max_error_rel: None,
            lock_boundary: false,
            boundary_weight: 2.0,
            optimal_placement: true,
            max_normal_turn_deg: 60.0,
            min_quality: 0.1,
            polish: true,
            exact_greedy: false,
        }
    }
}

impl Params {
    /// Parameters that decimate to `n` faces, other fields at their defaults.
    pub fn to_faces(n: usize) -> Self {
        Self { target_faces: Some(n), ..Self::default() }
    }

    /// Checks every field's range and that a target is set.
    ///
    /// # Errors
    /// [`Error::NoTarget`] or [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<(), Error> {
        if self.target_faces.is_none() && self.target_ratio.is_none() && self.max_error_rel.is_none() {
            return Err(Error::NoTarget);
        }
        let bad = |name, value, range| Err(Error::InvalidParameter { name, value, range });
        // A target of zero faces cannot be meant: the decimator would run until every
        // collapse is refused and hand back a tetrahedron.
        if self.target_faces == Some(0) {
            return bad("target_faces", 0.0, "an integer >= 1");
        }
        if let Some(r) = self.target_ratio
            && !(r > 0.0 && r <= 1.0)
        {
            return bad("target_ratio", r, "(0, 1]");
        }
        if let Some(e) = self.max_error_rel
            && !(e > 0.0 && e.is_finite())
        {
            return bad("max_error_rel", e, "a finite number > 0");
        }
        if !(self.boundary_weight >= 0.0 && self.boundary_weight.is_finite()) {
            return bad("boundary_weight", self.boundary_weight, "a finite number >= 0");
        }
        if !(self.max_normal_turn_deg > 0.0 && self.max_normal_turn_deg <= 180.0) {
            return bad("max_normal_turn_deg", self.max_normal_turn_deg, "(0, 180]");
        }
        if !(0.0..1.0).contains(&self.min_quality) {
            return bad("min_quality", self.min_quality, "[0, 1)");
        }
        Ok(())
    }

    /// The face count to stop at for an input of `n_faces` (0 when only `max_error_rel` is set).
    pub fn target_face_count(&self, n_faces: usize) -> usize {
        let by_count = self.target_faces.unwrap_or(0);
        let by_ratio = self.target_ratio.map_or(0, |r| (r * n_faces as f64).round() as usize);
        by_count.max(by_ratio)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_the_field() {
        assert_eq!(Params::default().validate(), Err(Error::NoTarget));
        let p = Params { target_ratio: Some(1.5), ..Params::default() };
        assert!(matches!(p.validate(), Err(Error::InvalidParameter { name: "target_ratio", .. })));
        assert!(Params::to_faces(10).validate().is_ok());
    }

    #[test]
    fn whichever_target_comes_first_wins() {
        let p = Params { target_faces: Some(100), target_ratio: Some(0.5), ..Params::default() };
        assert_eq!(p.target_face_count(1000), 500);
        assert_eq!(p.target_face_count(100), 100);
    }
}
