//! [`Params`]: every knob of the stylization, with the reference's defaults and the paper's
//! artistic controls.
//!
//! `Params` deserialises (serde, `deny_unknown_fields`, every field optional) from a TOML table
//! such as a pipeline's `[stylize]` section:
//!
//! ```toml
//! lambda = 0.3
//! axis_weights = [1.0, 1.0, 0.5]
//! orientation = { euler_deg = [0.0, 0.0, 45.0] }
//! target = "icosahedron"
//! handles = [0, { nearest = [0.1, 0.2, 0.3] }]
//! acceleration = { anderson = { m = 5 } }
//!
//! [[regions]]
//! select = { box = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 1.0] } }
//! lambda = 0.0
//! orientation = { euler_deg = [0.0, 0.0, 30.0] }
//! rings = 3
//! ```

use serde::Deserialize;

use crate::rotation::{self, Mat3};
use crate::{Error, Polyhedron};

/// Parameters of cubic stylization \[LJ19\]. `Default` is what the authors' command-line
/// program effectively runs with (algorithms.md section 1, "Reference defaults").
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Cubeness weight `lambda` of \[LJ19\] eq. 1: 0 keeps the shape (pure ARAP), larger values
    /// make it more cubic. Dimensionless in the reference's normalised frame (largest
    /// bounding-box side 1), so the same value means the same on any scale. Range `[0, inf)`,
    /// useful `0..~1` (the paper's figures); above [`LAMBDA_DEGRADES_ABOVE`] the cubeness term
    /// overwhelms the ARAP energy and the surface creases ([`Params::warnings`]). Default 0.2,
    /// the reference's.
    pub lambda: f64,
    /// Initial ADMM penalty `rho` of every vertex (\[B11\] section 3.4.1). Range `(0, inf)`.
    /// Default `1e-3`, the reference's; it adapts by residual balancing.
    pub rho0: f64,
    /// Absolute ADMM tolerance `ABSTOL` (\[B11\] eq. 3.12). Range `(0, inf)`. Default `1e-5`,
    /// the reference's.
    pub abstol: f64,
    /// Relative ADMM tolerance `RELTOL` (\[B11\] eq. 3.12). Range `(0, inf)`. Default `1e-3`,
    /// the reference's.
    pub reltol: f64,
    /// Residual-balancing ratio `mu` (\[B11\] eq. 3.13): `rho` changes when one residual exceeds
    /// `mu` times the other. Range `(1, inf)`. Default 10, the reference's (and \[B11\]'s).
    pub mu: f64,
    /// Residual-balancing factor `tau` (\[B11\] eq. 3.13) by which `rho` grows or shrinks.
    /// Range `(1, inf)`. Default 2, the reference's (and \[B11\]'s).
    pub tau: f64,
    /// Cap on ADMM iterations per vertex per local step. Range `>= 1`. Default 100, the
    /// reference's. A vertex that hits it keeps its previous rotation unless the last iterate
    /// lowers its energy.
    pub max_admm_iterations: usize,
    /// Cap on outer (local-global) iterations. Range `>= 1`. Default 1000, the reference's.
    pub max_iterations: usize,
    /// Stop when `reldV = max|U - U_prev| / max|U - V| < reldv_tolerance` (infinity norms over
    /// all coordinates). Range `(0, 1)`. Default `1e-3`, the reference's.
    pub reldv_tolerance: f64,
    /// Per-axis weights `(w_x, w_y, w_z)` of the cubeness term `lambda a_i sum_k w_k |(Q^T R_i
    /// n_i)_k|` (\[LJ19\] section 5, "per-axis"). `w_k` penalises the `k`-th component of every
    /// rotated normal, so it pushes normals off that axis: with `[1, 0, 0]` nothing is left
    /// facing +-x and the surface leans towards being parallel to x, staying round across it
    /// (no weight snaps its normals onto y or z); the cube's `[1, 1, 1]` snaps normals onto
    /// all three axes. A weight of 0 leaves that component free. Each in `[0, inf)`. Default `[1, 1, 1]` (the plain 1-norm of
    /// \[LJ19\] eq. 1).
    pub axis_weights: [f64; 3],
    /// A painted per-vertex `lambda_i` (\[LJ19\] section 5): one value `>= 0` per input vertex,
    /// replacing the global [`Params::lambda`] (regions then blend on top). Default `None`.
    pub lambda_map: Option<Vec<f64>>,
    /// Regions with their own `lambda` and orientation, applied in order (see [`Region`]).
    /// Default none.
    pub regions: Vec<Region>,
    /// The cube's frame `Q` (\[LJ19\] section 5, "orientation"): the columns of `Q` are the
    /// axes the normals are pulled to, in the input's frame. Default the identity (the
    /// reference aligns with the coordinate axes).
    pub orientation: Orientation,
    /// The target polyhedron `B` of the generalised term `lambda a_i |B Q^T R_i n_i|_1`
    /// (\[LJ19\] section 5, "polyhedral stylization"): a built-in name or a list of normals (see
    /// [`Polyhedron`]). Default `"cube"` (`B = I`, the paper's eq. 1).
    pub target: Polyhedron,
    /// Per-vertex integer labels for [`Selection::Label`] regions (for example a segmentation
    /// file read by the command line): one per input vertex. Default `None`.
    pub labels: Option<Vec<u32>>,
    /// Pinned handles: vertices that stay exactly at their rest positions (\[LJ19\] section 5).
    /// Default none (then one vertex per connected component is fixed, which removes only the
    /// translation; see [`Params::gauge`]).
    pub handles: Vec<Handle>,
    /// Where a connected component without a handle is placed: the energy sees only edge
    /// vectors, so it fixes such a component's shape but not its translation. Default
    /// [`Gauge::PinnedVertex`], the reference's.
    pub gauge: Gauge,
    /// Keep a vertex's previous rotation when the ADMM result would raise its local energy,
    /// which makes the total energy non-increasing (the reference has no such guard). Default
    /// `true`; at convergence it changes nothing.
    pub monotone: bool,
    /// Treat negative cotangent weights (edges whose two opposite angles sum past 180 degrees,
    /// common on decimated meshes) as zero. With them the ARAP energy of \[LJ19\] eq. 1 is not
    /// bounded below and a vertex can shoot out along an obtuse fan (seen on the bunny
    /// decimated to 2k faces: negative total ARAP energy and a spike). The reference keeps
    /// them; default `false` so that results match the reference, and the pipeline turns it
    /// on for its coarse meshes.
    pub nonnegative_weights: bool,
    /// Which linear system the global step solves. Default [`GlobalSystem::Reference`], the
    /// authors' program's.
    pub global_system: GlobalSystem,
    /// Optional acceleration of the local-global iteration. Default [`Acceleration::None`]
    /// (the plain iteration of the paper), so that results follow the reference's; the
    /// pipeline defaults to Anderson on its coarse meshes, where it was measured on every
    /// shared mesh at three resolutions ([`Params::for_decimated`]).
    pub acceleration: Acceleration,
    /// Where every vertex's ADMM variables `z` and `u` start. Default
    /// [`AdmmStart::Reference`], the authors' program's start, so that runs follow the
    /// reference's iteration counts (spot.obj 115 against its 126 with it, 110 from zero;
    /// the same final energy to 1e-6 either way).
    pub admm_start: AdmmStart,
}

/// The translation of a connected component without a handle (its gauge: the energy of
/// \[LJ19\] eq. 1 and the local step see only edge vectors, and the component's pinned vertex
/// only makes the global step's system definite).
///
/// The choice translates the component's result and changes nothing else: the iteration runs
/// with the pinned vertex either way, so the iterations and energies are the same bit for bit.
/// It matters when results are compared: with [`Gauge::PinnedVertex`] two runs whose
/// shapes agree closely but whose pinned vertices differ (a decimated mesh's first corner is
/// not the full mesh's) are offset by how their shapes differ near their own pins, measured at
/// half of the bunny's Hausdorff mean; [`Gauge::Centroid`] makes the offset the
/// least-squares one, so the two results only differ by their shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Gauge {
    /// The first corner of the component's first face stays at its rest position, bit for
    /// bit: the reference pins that vertex (algorithms.md section 1).
    #[default]
    PinnedVertex,
    /// The component is translated, after the iteration, so that the mean of its vertices
    /// weighted by their rest barycentric areas `a_i` (the weights of the cubeness term) is
    /// the rest one: the result of fixing each component's mean instead of one vertex.
    Centroid,
}

/// The start of the ADMM variables `z`, `u` (algorithms.md: "the reference starts z and u
/// random in [-1,1]; zero is as good").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AdmmStart {
    /// The authors' program's values: Eigen's `setRandom` (entries `-1 + 2 rand() / RAND_MAX`)
    /// on `z` then `u` after glibc's unseeded `rand()`, drawn in the input's vertex order.
    /// Deterministic. Only the cube has this start (a three-entry split); other targets start
    /// from zero.
    #[default]
    Reference,
    /// `z = u = 0`.
    Zero,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            lambda: 0.2,
            rho0: 1e-3,
            abstol: 1e-5,
            reltol: 1e-3,
            mu: 10.0,
            tau: 2.0,
            max_admm_iterations: 100,
            max_iterations: 1000,
            reldv_tolerance: 1e-3,
            axis_weights: [1.0; 3],
            lambda_map: None,
            regions: Vec::new(),
            orientation: Orientation::IDENTITY,
            target: Polyhedron::Cube,
            labels: None,
            handles: Vec::new(),
            gauge: Gauge::PinnedVertex,
            monotone: true,
            nonnegative_weights: false,
            global_system: GlobalSystem::Reference,
            acceleration: Acceleration::None,
            admm_start: AdmmStart::Reference,
        }
    }
}

/// A rotation `Q` (orthonormal, determinant +1) giving the cube's axes as its columns.
///
/// Deserialises from `{ euler_deg = [x, y, z] }` (see [`Orientation::from_euler_deg`]) or
/// `{ matrix = [[..], [..], [..]] }` (rows), validated.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(try_from = "OrientationSpec")]
pub struct Orientation {
    matrix: Mat3,
}

/// Tolerance on `|Q^T Q - I|` and `|det Q - 1|` for a user-given matrix: matrices typed with
/// 9 or more significant digits pass, anything visibly non-orthonormal fails.
const ORTHONORMAL_TOL: f64 = 1e-6;

impl Orientation {
    /// The identity: the coordinate axes.
    pub const IDENTITY: Self = Self { matrix: rotation::IDENTITY };

    /// `Q = Rz(z) Ry(y) Rx(x)`, angles in degrees: rotate about the x axis first, then y,
    /// then z (all about the fixed input axes).
    pub fn from_euler_deg([x, y, z]: [f64; 3]) -> Result<Self, Error> {
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(Error::InvalidParam {
                name: "orientation.euler_deg",
                reason: format!("angles must be finite, got {:?}", [x, y, z]),
            });
        }
        let (sx, cx) = x.to_radians().sin_cos();
        let (sy, cy) = y.to_radians().sin_cos();
        let (sz, cz) = z.to_radians().sin_cos();
        let rx = [[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]];
        let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
        let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
        Ok(Self { matrix: rotation::mul(&rz, &rotation::mul(&ry, &rx)) })
    }

    /// A given matrix (rows), which must be orthonormal with determinant +1 up to `1e-6`.
    /// It is re-orthonormalised exactly (the nearest rotation) before use.
    pub fn from_matrix(m: Mat3) -> Result<Self, Error> {
        let finite = m.iter().flatten().all(|x| x.is_finite());
        let mtm = rotation::mul(&rotation::transpose(&m), &m);
        let off = (0..3)
            .flat_map(|i| (0..3).map(move |j| (i, j)))
            .map(|(i, j)| (mtm[i][j] - if i == j { 1.0 } else { 0.0 }).abs())
            .fold(0.0, f64::max);
        let d = rotation::det(&m);
        if !finite || off > ORTHONORMAL_TOL || (d - 1.0).abs() > ORTHONORMAL_TOL {
            return Err(Error::InvalidParam {
                name: "orientation.matrix",
                reason: format!(
                    "must be a rotation (orthonormal, determinant +1), got {m:?} with |Q^T Q - I| = {off:.3e} and det {d}"
                ),
            });
        }
        // The nearest rotation to M maximises tr(R M^T).
        Ok(Self { matrix: rotation::fit_rotation(&rotation::transpose(&m)) })
    }

    /// The matrix `Q` (rows).
    pub fn matrix(&self) -> Mat3 {
        self.matrix
    }

    /// `P Q`: the orientation carried along by a rotation `P` of the input.
    pub fn rotated_by(&self, p: &Orientation) -> Orientation {
        Orientation { matrix: rotation::mul(&p.matrix, &self.matrix) }
    }
}

impl Default for Orientation {
    fn default() -> Self {
        Self::IDENTITY
    }
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
enum OrientationSpec {
    EulerDeg([f64; 3]),
    Matrix(Mat3),
}

impl TryFrom<OrientationSpec> for Orientation {
    type Error = Error;
    fn try_from(spec: OrientationSpec) -> Result<Self, Error> {
        match spec {
            OrientationSpec::EulerDeg(a) => Orientation::from_euler_deg(a),
            OrientationSpec::Matrix(m) => Orientation::from_matrix(m),
        }
    }
}

/// A set of vertices with their own `lambda` and, optionally, their own target frame.
///
/// Each vertex gets a weight `w_i = blend * m_i`, `m_i` the selection's indicator smoothed over
/// `rings` rings of the mesh graph (see `regions.rs`); then `lambda_i <- (1 - w_i) lambda_i +
/// w_i lambda` and, with an `orientation`, the vertex's frame becomes the weighted quaternion
/// average of its frame so far and the region's. Later regions apply on top of earlier ones.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Which vertices.
    pub select: Selection,
    /// The region's `lambda`, `>= 0`; `None` keeps the value it would have had.
    #[serde(default)]
    pub lambda: Option<f64>,
    /// The region's cube frame; `None` keeps the global one.
    #[serde(default)]
    pub orientation: Option<Orientation>,
    /// Blend weight in `[0, 1]` between the value outside the region (0) and the region's
    /// own (1). Default 1.
    #[serde(default = "one")]
    pub blend: f64,
    /// Width of the transition at the region's border, in rings of the mesh graph: the
    /// weight ramps from 0 to `blend` over about `rings` rings on each side, so neither
    /// `lambda` nor the frame jumps (a jump in the frame leaves a visible seam). Range
    /// `0..=1000`. Default 0: a hard border, as the paper's painted regions.
    #[serde(default)]
    pub rings: usize,
}

/// Most rings of a region's transition: each ring is one smoothing pass over the mesh graph,
/// and a thousand rings already spans any mesh the pipeline stylizes.
const MAX_RINGS: usize = 1000;

fn one() -> f64 {
    1.0
}

/// How a [`Region`] selects its vertices.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Selection {
    /// Vertices whose rest position (input frame) lies in the closed axis-aligned box.
    Box {
        /// Per-axis minimum.
        min: [f64; 3],
        /// Per-axis maximum.
        max: [f64; 3],
    },
    /// Vertices with an index in one of the half-open ranges `[start, end)`.
    Vertices(Vec<[usize; 2]>),
    /// Vertices whose entry in [`Params::labels`] equals this label.
    Label(u32),
}

impl Selection {
    /// Whether vertex `vi` at rest position `p` (input frame) with label `label` (from
    /// [`Params::labels`], if any) is selected.
    pub fn contains(&self, vi: usize, p: [f64; 3], label: Option<u32>) -> bool {
        match self {
            Selection::Box { min, max } => (0..3).all(|k| p[k] >= min[k] && p[k] <= max[k]),
            Selection::Vertices(ranges) => ranges.iter().any(|&[s, e]| vi >= s && vi < e),
            Selection::Label(l) => label == Some(*l),
        }
    }
}

/// A pinned handle, resolved to a vertex index when the [`crate::Stylizer`] is built.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum Handle {
    /// A vertex index.
    Vertex(usize),
    /// The vertex nearest to a point (input frame); ties go to the smallest index.
    Nearest {
        /// The point.
        nearest: [f64; 3],
    },
}

/// Acceleration of the local-global fixed-point iteration.
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Acceleration {
    /// The plain local-global iteration of \[LJ19\].
    #[default]
    None,
    /// Anderson acceleration (type II) over the last `m` iterates of the deformed positions,
    /// safeguarded: a step that does not lower the energy is replaced by the plain one.
    ///
    /// It also solves each local step [`ANDERSON_TIGHTENING`] times more tightly (`abstol` and
    /// `reltol` divided by it). Anderson treats the iteration as a fixed-point map of the
    /// positions alone. With the reference's tolerances the warm-started ADMM stops after
    /// about one iteration per vertex (1.1 on bumpy.obj), so the rotations still depend on the
    /// `z`, `u` carried over from earlier outer iterations, and the map is not a function of
    /// the positions. The slow mode of the plain run is that drift of the ADMM state. On
    /// bumpy.obj, accelerating the positions alone with the reference's tolerances took 46
    /// iterations but stopped 1.1% above the plain energy; adding `z`, `u` to the accelerated
    /// vector (in several scalings) never reached the plain energy in fewer than 73. With the
    /// tighter local step it takes 24 iterations, at 5.4 ADMM iterations per vertex, and
    /// ends 0.04% below the plain energy.
    ///
    /// After Anderson's step, each connected component without a handle is also
    /// turned once more by the rigid rotation its last plain step made (rotation momentum,
    /// see `rigid.rs`): the other slow mode is a whole component slowly turning towards the
    /// axes, which a linear extrapolation cannot follow (kleinBottle.obj: 212 iterations
    /// without it, 54 with it, against 432 plain).
    Anderson {
        /// History length, `1..=20`; 5 is typical.
        m: usize,
    },
}

/// The global step's linear system (\[LJ19\] Algorithm 1, line 7; algorithms.md, "global
/// step"). Both share the local step, whose spokes and rims carry each edge's full cotangent
/// weight `w_jk = 1/2 (cot alpha + cot beta)`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GlobalSystem {
    /// The reference's (libigl `cotmatrix`, `arap_rhs` with spokes and rims,
    /// `min_quad_with_fixed`): the cotangent Laplacian, and a right-hand side in which each
    /// face's half-edges carry that face's own half-cotangent `1/2 cot` times the face's mean
    /// rotation. The matrix is the sum of the faces' Dirichlet energies, positive
    /// semi-definite on every mesh, so the pinned system always factors and its energy cannot
    /// go negative, obtuse triangles or not.
    #[default]
    Reference,
    /// The exact minimiser of the local step's energy: every half-edge carries its edge's
    /// full weight in the matrix and the right-hand side too. The energy then never rises
    /// from one iteration to the next, but where cotangent weights are negative (obtuse
    /// fans, common on decimated meshes) the matrix is indefinite: the energy is unbounded
    /// below, results grow spikes, and a mesh of several components may not factor at all.
    /// Kept for the monotone energy, which the property tests check.
    Consistent,
}

/// How much more tightly [`Acceleration::Anderson`] solves the local step: ADMM's `abstol`
/// and `reltol` are divided by this (1e-6 and 1e-4 from the defaults). With 100 instead, the
/// local step costs about twice as much again and saves no outer iterations: bumpy.obj takes
/// 25 iterations against 24.
pub const ANDERSON_TIGHTENING: f64 = 10.0;

/// The `lambda` above which [`Params::warnings`] warns: spot stylized at 2 is a clean blocky
/// cow, at 5 and 10 its flat sides crease and fold.
pub const LAMBDA_DEGRADES_ABOVE: f64 = 2.0;

impl Params {
    /// The defaults for a decimated (coarse) mesh, the pipeline's stylization stage: the
    /// reference's [`Params::default`] except for two fields.
    ///
    /// - `nonnegative_weights = true`: decimation leaves many obtuse triangles, and their
    ///   negative cotangent weights make the ARAP energy unbounded below (the bunny decimated
    ///   to 2,000 faces ends with a negative ARAP energy and a spike with signed weights);
    ///   counted as zero, the energy is a sum of squares in every iteration.
    /// - `acceleration = Anderson { m: 5 }`: on coarse meshes it reaches the plain
    ///   iteration's energy in several times fewer outer iterations, measured on every shared
    ///   mesh at 2k, 5k and 20k faces (docs/stylization.md, "Anderson acceleration in the
    ///   pipeline").
    ///
    /// Everything else (lambda, the ADMM constants, the stopping rule, the gauge) stays the
    /// reference's, so that a decimated mesh is stylized as the authors' program would, only
    /// safely and sooner.
    pub fn for_decimated() -> Self {
        Self { nonnegative_weights: true, acceleration: Acceleration::Anderson { m: 5 }, ..Self::default() }
    }

    /// Values that are valid but unwise, one sentence each (empty when there are none): a
    /// `lambda` above [`LAMBDA_DEGRADES_ABOVE`], globally or in a region.
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let lambdas = std::iter::once(self.lambda).chain(self.regions.iter().filter_map(|r| r.lambda));
        if let Some(l) = lambdas.chain(self.lambda_map.iter().flatten().copied()).reduce(f64::max)
            && l > LAMBDA_DEGRADES_ABOVE
        {
            out.push(format!(
                "lambda {l} is above {LAMBDA_DEGRADES_ABOVE}, where the cubeness term overwhelms the \
                 shape and the surface creases and folds; the useful range is 0 to about 1"
            ));
        }
        out
    }

    /// Checks ranges; every violation names the field.
    pub fn validate(&self) -> Result<(), Error> {
        fn check(
            ok: bool,
            name: &'static str,
            value: impl std::fmt::Debug,
            range: &str,
        ) -> Result<(), Error> {
            if ok {
                Ok(())
            } else {
                Err(Error::InvalidParam { name, reason: format!("must be {range}, got {value:?}") })
            }
        }
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let nonneg = |x: f64| x.is_finite() && x >= 0.0;
        check(nonneg(self.lambda), "lambda", self.lambda, "finite and >= 0")?;
        check(pos(self.rho0), "rho0", self.rho0, "finite and > 0")?;
        check(pos(self.abstol), "abstol", self.abstol, "finite and > 0")?;
        check(pos(self.reltol), "reltol", self.reltol, "finite and > 0")?;
        check(self.mu.is_finite() && self.mu > 1.0, "mu", self.mu, "finite and > 1")?;
        check(self.tau.is_finite() && self.tau > 1.0, "tau", self.tau, "finite and > 1")?;
        check(self.max_admm_iterations >= 1, "max_admm_iterations", self.max_admm_iterations, ">= 1")?;
        check(self.max_iterations >= 1, "max_iterations", self.max_iterations, ">= 1")?;
        check(pos(self.reldv_tolerance), "reldv_tolerance", self.reldv_tolerance, "finite and > 0")?;
        check(
            self.axis_weights.iter().all(|&w| nonneg(w)),
            "axis_weights",
            self.axis_weights,
            "finite and >= 0",
        )?;
        if let Some(map) = &self.lambda_map
            && let Some((vi, &x)) = map.iter().enumerate().find(|(_, x)| !nonneg(**x))
        {
            return Err(Error::InvalidParam {
                name: "lambda_map",
                reason: format!("value of vertex {vi} must be finite and >= 0, got {x}"),
            });
        }
        for r in &self.regions {
            if let Some(l) = r.lambda {
                check(nonneg(l), "regions.lambda", l, "finite and >= 0")?;
            }
            check(
                r.blend.is_finite() && (0.0..=1.0).contains(&r.blend),
                "regions.blend",
                r.blend,
                "in [0, 1]",
            )?;
            check(r.rings <= MAX_RINGS, "regions.rings", r.rings, "at most 1000")?;
            if matches!(r.select, Selection::Label(_)) && self.labels.is_none() {
                return Err(Error::InvalidParam {
                    name: "regions.select.label",
                    reason: "needs per-vertex labels (params.labels or a label file)".into(),
                });
            }
        }
        self.target.normals()?;
        if self.target != Polyhedron::Cube && self.axis_weights != [1.0; 3] {
            return Err(Error::InvalidParam {
                name: "axis_weights",
                reason: format!("apply to the cube target only, got {:?}", self.axis_weights),
            });
        }
        if let Acceleration::Anderson { m } = self.acceleration {
            check((1..=20).contains(&m), "acceleration.anderson.m", m, "in 1..=20")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_reference() {
        let p = Params::default();
        assert_eq!((p.lambda, p.rho0, p.abstol, p.reltol), (0.2, 1e-3, 1e-5, 1e-3));
        assert_eq!((p.mu, p.tau, p.max_admm_iterations, p.max_iterations), (10.0, 2.0, 100, 1000));
        assert_eq!(p.reldv_tolerance, 1e-3);
        p.validate().unwrap();
    }

    #[test]
    fn decimated_defaults_differ_from_the_reference_in_two_fields() {
        let d = Params::for_decimated();
        d.validate().unwrap();
        assert!(d.nonnegative_weights && !Params::default().nonnegative_weights);
        assert_eq!(d.acceleration, Acceleration::Anderson { m: 5 });
        let back = Params { nonnegative_weights: false, acceleration: Acceleration::None, ..d };
        assert_eq!(back, Params::default());
    }

    #[test]
    fn deserialises_a_toml_table() {
        let text = r#"
            lambda = 0.3
            axis_weights = [1.0, 1.0, 0.5]
            orientation = { euler_deg = [0.0, 0.0, 90.0] }
            handles = [3, { nearest = [0.1, 0.2, 0.3] }]
            acceleration = { anderson = { m = 5 } }

            [[regions]]
            select = { box = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 1.0] } }
            lambda = 0.0

            [[regions]]
            select = { vertices = [[0, 10], [20, 30]] }
            orientation = { matrix = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]] }
            blend = 0.5
            rings = 3
        "#;
        let p: Params = toml::from_str(text).unwrap();
        assert_eq!(p.lambda, 0.3);
        assert_eq!(p.axis_weights, [1.0, 1.0, 0.5]);
        assert_eq!(p.handles, vec![Handle::Vertex(3), Handle::Nearest { nearest: [0.1, 0.2, 0.3] }]);
        assert_eq!(p.acceleration, Acceleration::Anderson { m: 5 });
        assert_eq!(p.regions.len(), 2);
        assert_eq!(p.regions[1].blend, 0.5);
        assert_eq!((p.regions[0].rings, p.regions[1].rings), (0, 3));
        let t: Params = toml::from_str("target = { normals = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]] }").unwrap();
        assert_eq!(t.target, Polyhedron::Normals(vec![[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]));
        t.validate().unwrap();
        let q = p.orientation.matrix();
        let q2 = p.regions[1].orientation.unwrap().matrix();
        for i in 0..3 {
            for j in 0..3 {
                assert!((q[i][j] - q2[i][j]).abs() < 1e-15);
            }
        }
        assert!(p.regions[1].select.contains(25, [9.0; 3], None));
        assert!(!p.regions[1].select.contains(10, [0.0; 3], None));
        assert!(p.regions[0].select.contains(99, [0.0, 0.5, 1.0], None));
        assert!(Selection::Label(3).contains(0, [0.0; 3], Some(3)));
        assert!(!Selection::Label(3).contains(0, [0.0; 3], Some(2)));
        p.validate().unwrap();
        assert_eq!(toml::from_str::<Params>("").unwrap(), Params::default());
    }

    #[test]
    fn rejects_unknown_fields_and_bad_values() {
        assert!(toml::from_str::<Params>("lamda = 0.3").is_err());
        let bad = "orientation = { matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]] }";
        let err = toml::from_str::<Params>(bad).unwrap_err().to_string();
        assert!(err.contains("rotation"), "{err}");
        let p = Params { lambda: -1.0, ..Params::default() };
        assert!(matches!(p.validate(), Err(Error::InvalidParam { name: "lambda", .. })));
        let p = Params { lambda_map: Some(vec![0.1, f64::NAN]), ..Params::default() };
        assert!(p.validate().is_err());
        let p = Params { target: Polyhedron::Octahedron, axis_weights: [1.0, 1.0, 0.5], ..Params::default() };
        assert!(matches!(p.validate(), Err(Error::InvalidParam { name: "axis_weights", .. })));
        let p = Params { target: Polyhedron::Normals(vec![]), ..Params::default() };
        assert!(matches!(p.validate(), Err(Error::InvalidParam { name: "target.normals", .. })));
        let region =
            Region { select: Selection::Label(1), lambda: None, orientation: None, blend: 1.0, rings: 0 };
        let p = Params { regions: vec![region], ..Params::default() };
        assert!(matches!(p.validate(), Err(Error::InvalidParam { name: "regions.select.label", .. })));
    }

    #[test]
    fn euler_angles_compose_about_fixed_axes() {
        let q = Orientation::from_euler_deg([0.0, 0.0, 90.0]).unwrap().matrix();
        // Rz(90) sends x to y.
        let x = rotation::mul_vec(&q, [1.0, 0.0, 0.0]);
        assert!((x[1] - 1.0).abs() < 1e-15 && x[0].abs() < 1e-15);
        let q = Orientation::from_euler_deg([90.0, 90.0, 0.0]).unwrap().matrix();
        // Rx first: y -> z; then Ry(90): z -> x.
        let y = rotation::mul_vec(&q, [0.0, 1.0, 0.0]);
        assert!((y[0] - 1.0).abs() < 1e-15, "{y:?}");
    }
}
