//! [`Params`]: the options of the upsampler, with their documented defaults.

/// What the transform of a vertex is once the vertex exists.
///
/// Every vertex carries a linear map `A_v` (3x3). It is set when the vertex is created or moved
/// by a split (both halves of a split get the split's fitted map) and serves as the
/// regularisation target of the next fit whose stencil is centred on it (see
/// [`Params::regularization`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TransformUpdate {
    /// The map and the deformed position of a vertex stay as its last split left them; a split
    /// changes only the two vertices it creates. This is \[MS11\]'s placement rule taken
    /// literally, and the default: it keeps the sharp creases a cubic stylization makes
    /// (measured in the crate docs).
    #[default]
    Kept,
    /// After each split, every vertex of the new one-rings of `s` and `t` refits its map on its
    /// own (changed) stencil and is re-placed with it, `Q[v] = A_v (p_v - p̄) + q̄`. This is an
    /// affine-invariant local smoothing of the deformation: exact for affine deformations, but
    /// it rounds what is not locally affine (creases) and costs about eight fits per split.
    Refit,
}

/// Options of [`crate::upsample`].
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Relative conditioning threshold `tau` of the stencil fit: dimensionless, in `[0, 1]`,
    /// default `1e-3`.
    ///
    /// A stencil's rest covariance `C = sum_j (p_j - p̄)(p_j - p̄)^T` has eigenvalues
    /// `sigma_1 >= sigma_2 >= sigma_3` with eigenvectors `v_k`. Direction `k` is taken as
    /// determined by the data when `sigma_k >= tau * sigma_1`, i.e. when the stencil's rms
    /// thickness along `v_k` is at least `sqrt(tau)` (about 3 %) of its extent; there the fit
    /// is plain least squares. A thinner direction gets a Tikhonov term pulling `A v_k`
    /// towards the prior `A_0 v_k` (the map of the split vertex), with weight
    /// `lambda_k = tau * sigma_1 - sigma_k`, so a perfectly flat direction takes the prior's
    /// image outright and the weight falls continuously to zero at the threshold.
    /// `0` disables regularisation except for coincident points; `1` regularises every
    /// direction but the widest.
    pub regularization: f64,
    /// What a vertex's map is once it exists: default [`TransformUpdate::Kept`].
    pub transform: TransformUpdate,
}

impl Default for Params {
    fn default() -> Self {
        // 1e-3 is this crate's choice (MS11 do not regularise): one-rings of fine levels on
        // smooth scans are thinner than that and take their normal column from the coarser
        // fit (84 % of the fits on igea-loop-1m), while coarse one-rings mostly span 3-D.
        Self { regularization: 1e-3, transform: TransformUpdate::default() }
    }
}

impl Params {
    /// Checks the ranges documented on each field.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParam`] naming the field.
    pub fn validate(&self) -> Result<(), crate::Error> {
        if !(0.0..=1.0).contains(&self.regularization) {
            return Err(crate::Error::InvalidParam {
                name: "regularization",
                value: self.regularization,
                why: "must be a number in [0, 1]",
            });
        }
        Ok(())
    }
}
