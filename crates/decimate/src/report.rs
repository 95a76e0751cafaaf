//! [`Report`]: what a decimation achieved and why it stopped.

use serde::Serialize;

/// Why the collapse loop ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The face count reached the target.
    TargetReached,
    /// Every remaining candidate was refused by a guard, the error limit or a lock.
    NoValidCollapse,
}

/// Candidates refused, per guard (a candidate refused in several passes counts each time).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Rejections {
    /// The link condition failed: the collapse would make the surface non-manifold.
    pub link: usize,
    /// An interior edge joins two boundary vertices: the collapse would pinch the surface into
    /// a non-manifold vertex.
    pub boundary_bridge: usize,
    /// The collapse would close a tetrahedron (or erase a lone triangle) into a degenerate
    /// double-sided sheet.
    pub tetrahedron: usize,
    /// A surviving face's normal would turn past `max_normal_turn_deg`.
    pub normal_flip: usize,
    /// A surviving face would become a sliver below `min_quality`.
    pub sliver: usize,
    /// The collapse's error exceeds `max_error_rel`.
    pub error_limit: usize,
}

/// The outcome of [`crate::decimate()`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Faces of the input.
    pub input_faces: usize,
    /// The face count aimed for (0 when only an error limit was given).
    pub target_faces: usize,
    /// Faces of the coarse mesh.
    pub faces: usize,
    /// Vertices of the coarse mesh.
    pub vertices: usize,
    /// Number of collapses (history records).
    pub collapses: usize,
    /// The largest collapse error, as a distance relative to the bounding-box diagonal (the
    /// square root of the largest record's `error`).
    pub max_error_rel: f64,
    /// Why the loop ended.
    pub stop: StopReason,
    /// Sweeps over the queue (the first plus the re-queuings of refused edges).
    pub passes: usize,
    /// Local rounds (cell by cell, up to a cost threshold) made before the global queue.
    pub local_rounds: usize,
    /// Vertices never collapsed because they are non-manifold, on a non-manifold edge or on a
    /// face with a repeated corner.
    pub locked_vertices: usize,
    /// Refused candidates per guard.
    pub rejected: Rejections,
    /// Coarse vertices the final fit to the input moved (`Params::polish`; 0 when off).
    pub polished_vertices: usize,
}

impl Report {
    /// Whether the decimation stopped above the face count it aimed for.
    pub fn missed_target(&self) -> bool {
        self.target_faces > 0 && self.faces > self.target_faces
    }

    /// Whether the input was already at or below the target, so it was kept as it is.
    pub fn kept_input(&self) -> bool {
        self.target_faces > 0 && self.input_faces <= self.target_faces
    }

    /// [`Report::shortfall`], with the weld that fixes it when `input` (the mesh decimated)
    /// looks like a triangle soup or a surface split along seams.
    pub fn shortfall_on(&self, input: &cubist_mesh::TriMesh) -> Option<String> {
        let shortfall = self.shortfall()?;
        Some(match cubist_mesh::Seams::find(input).filter(cubist_mesh::Seams::should_weld) {
            Some(seams) => format!("{shortfall}; the input {}", seams.advice()),
            None => shortfall,
        })
    }

    /// Why the decimation stopped above its target and what to do, in one sentence; `None`
    /// when it reached it. The guard that refused most candidates names the cause.
    pub fn shortfall(&self) -> Option<String> {
        if !self.missed_target() {
            return None;
        }
        let r = &self.rejected;
        let mut guards = [
            (r.link + r.boundary_bridge, "the surface would become non-manifold"),
            (
                r.tetrahedron,
                "its parts are as small as they go (a closed part cannot have fewer than 4 faces, a lone triangle stays)",
            ),
            (r.normal_flip, "faces would flip (raise max_normal_turn_deg)"),
            (r.sliver, "faces would become slivers (lower min_quality)"),
            (r.error_limit, "the error would exceed max_error_rel (raise it)"),
        ];
        guards.sort_by_key(|g| std::cmp::Reverse(g.0));
        let mut why: Vec<String> =
            guards.iter().filter(|g| g.0 > 0).take(2).map(|g| format!("{} ({}x)", g.1, g.0)).collect();
        if self.locked_vertices > 0 {
            why.push(format!(
                "{} non-manifold vertices are locked (repair the mesh, or weld it if it is split)",
                self.locked_vertices
            ));
        }
        if self.collapses == 0 && why.is_empty() {
            why.push("no edge could be collapsed at all".to_owned());
        }
        Some(format!(
            "decimation stopped at {} faces, above its target of {} ({} collapses): {}",
            self.faces,
            self.target_faces,
            self.collapses,
            why.join("; ")
        ))
    }
}
