//! The final fit of the coarse positions to the input surface.
//!
//! Quadric placement puts each merged vertex where the sum of squared distances *from the
//! vertex* to its accumulated planes is least \[GH97\]. The Hausdorff distance measures the
//! other way round: from points of the input *to the coarse triangles*, whose interiors
//! interpolate their corners. The polish moves the coarse vertices to minimise that,
//! [Hoppe et al. 1993]'s distance energy with the correspondence held fixed:
//!
//! `E(x) = sum_i w_i (n_t(i) . (sum_k beta_ik x_c(i,k) - p_i))^2 + mu sum_c W_c |x_c - x0_c|^2`
//!
//! where each sample `p_i` of the input (the centroid of an input face, weight `w_i` its area;
//! every input face up to 20,000, else about 8 per coarse face, a stride over the input's
//! faces) is matched to its closest point on the faces around the coarse vertex its first
//! corner was merged into (barycentric `beta_i` on face `t(i)`, unit normal `n_t`), `x0` are
//! the quadric positions and `W_c = sum_t M_t[c][c]` the weight of the samples a vertex
//! carries, with `mu = 0.1`. The point-to-plane residual leaves tangential motion to the
//! regulariser, so vertices slide across the surface only as far as they must.
//!
//! One round: match (`closest.rs`), then a block-Jacobi preconditioned conjugate-gradient solve (15-18
//! iterations on igea-loop-1m; sequential sums, so the bits do not depend on the thread
//! count). A move that fails the decimator's own face guard (`guards::FaceCheck`) with a turn
//! limit of [`MAX_TURN_DEG`] and its `min_quality` is undone for the face's corners, until no
//! face complains. Two rounds (matching again from the fitted positions)
//! cost 3.5x the time for a little closeness (`docs/decimation.md`).
//!
//! > [Hoppe et al. 1993] H. Hoppe, T. DeRose, T. Duchamp, J. McDonald, W. Stuetzle, "Mesh
//! > optimization", SIGGRAPH 1993.

use cubist_mesh::math::{SymAdjugate, Vec3, add, cross, dot, norm, normalized, scale, sub};

use crate::closest::closest_on_triangle;
use crate::guards::FaceCheck;

/// Weight of the pull towards the quadric positions, relative to each vertex's share of the
/// matched input.
const MU: f64 = 0.1;

/// Input faces sampled per coarse face, at most (a stride over the input's faces) ...
const SAMPLES_PER_FACE: usize = 8;

/// ... but at least this many (all of a smaller input's faces). 20,000: with 50,000 the
/// polish sampled every face of rocker-arm and the bunny and took a sixth of their
/// decimation; with 20,000 (every second face of rocker-arm, every fourth of the bunny) it
/// costs about half that, and over 20 targets from 120 to 600 faces on rocker-arm the mean
/// distances rose by 1 % (geometric mean ratios to pymeshlab 0.700 -> 0.707 full to coarse,
/// 0.761 -> 0.767 coarse to full) while the maxima stayed (0.577 -> 0.577, 0.763 -> 0.746).
const MIN_SAMPLES: usize = 20_000;

/// One sample of the input, an input face's centroid: position (normalised frame), weight
/// (the face's area), and the coarse vertex (local numbering) whose faces are its candidates.
#[derive(Clone, Copy)]
struct Sample {
    p: Vec3,
    w: f64,
    vertex: u32,
}

/// The conjugate-gradient solve stops when the preconditioned residual has shrunk by this
/// factor, or after `CG_MAX_ITERATIONS`.
const CG_TOLERANCE: f64 = 1e-6;
const CG_MAX_ITERATIONS: usize = 100;

/// A polished vertex whose faces turn by more than this (degrees) goes back.
pub const MAX_TURN_DEG: f64 = 20.0;

/// What the polish needs from the decimator's final state, in the normalised frame.
pub struct Input<'a> {
    /// Input vertex positions (input units) and the map to the normalised frame.
    pub full: &'a [Vec3],
    pub to_frame: &'a dyn Fn(Vec3) -> Vec3,
    /// Input faces.
    pub full_faces: &'a [[u32; 3]],
    /// For each input vertex, the surviving vertex it was merged into (itself if it survived).
    pub coarse_of: &'a [u32],
    /// Current faces (full numbering), the surviving vertices, and the (alive) faces around
    /// each surviving vertex.
    pub faces: &'a [[u32; 3]],
    pub vertex_alive: &'a [bool],
    pub faces_of: &'a dyn Fn(usize) -> &'a [u32],
    /// Which surviving vertices may move, and where each is (normalised frame).
    pub movable: &'a dyn Fn(usize) -> bool,
    pub position: &'a dyn Fn(usize) -> Vec3,
    /// The guard each moved face must pass: [`MAX_TURN_DEG`] and the decimation's
    /// `min_quality`.
    pub check: FaceCheck,
}

/// New positions for the movable surviving vertices, starting from `position` (normalised
/// frame, full numbering): `(vertex, position)` for each vertex that moved, in increasing
/// order.
pub fn polish(input: &Input) -> Vec<(u32, Vec3)> {
    // Work on the surviving vertices only, numbered compactly in increasing full index. A
    // survivor's number is found by a search of that list rather than read from an array
    // over the full mesh: 2 MB less at the decimation's peak for a million faces.
    let vertices: Vec<u32> =
        (0..input.vertex_alive.len() as u32).filter(|&v| input.vertex_alive[v as usize]).collect();
    let local = |v: u32| vertices.binary_search(&v).map_or(u32::MAX, |l| l as u32);
    // The alive faces, in increasing full index, from the survivors' fans (a few thousand,
    // against a scan of every input face).
    let mut alive: Vec<u32> =
        vertices.iter().flat_map(|&v| (input.faces_of)(v as usize).iter().copied()).collect();
    alive.sort_unstable();
    alive.dedup();
    let faces: Vec<[u32; 3]> = alive.iter().map(|&fi| input.faces[fi as usize].map(local)).collect();
    let face_slot = |fi: u32| alive.binary_search(&fi).map_or(u32::MAX, |s| s as u32);
    let movable: Vec<bool> = vertices.iter().map(|&v| (input.movable)(v as usize)).collect();
    let start: Vec<Vec3> = vertices.iter().map(|&v| (input.position)(v as usize)).collect();
    // The matched input: the centroid of every `stride`-th input face, so that each coarse
    // face sees about `SAMPLES_PER_FACE` of them, weighted by its area, with the faces around
    // the vertex its first corner was merged into as the candidates for its closest point.
    let budget = (SAMPLES_PER_FACE * faces.len()).max(MIN_SAMPLES);
    let stride = input.full_faces.len().div_ceil(budget).max(1);
    let mut around_start = vec![0u32; vertices.len() + 1];
    for (l, &v) in vertices.iter().enumerate() {
        around_start[l + 1] = around_start[l] + (input.faces_of)(v as usize).len() as u32;
    }
    let around: Vec<u32> =
        vertices.iter().flat_map(|&v| (input.faces_of)(v as usize).iter().map(|&fi| face_slot(fi))).collect();
    // Each input vertex is a corner of about six faces: when the samples name more corners
    // than there are vertices, each vertex is mapped to the frame once, up front (the same
    // bits either way; on rocker-arm at 1 % 10,000 mappings instead of 30,000).
    let n_samples = input.full_faces.len().div_ceil(stride);
    let framed: Vec<Vec3> = if 3 * n_samples >= input.full.len() {
        input.full.iter().map(|&p| (input.to_frame)(p)).collect()
    } else {
        Vec::new()
    };
    let corner =
        |v: u32| framed.get(v as usize).copied().unwrap_or_else(|| (input.to_frame)(input.full[v as usize]));
    // Streamed into the system as they are made, never stored: 6 MB at the decimation's
    // peak for a million faces.
    let samples = input.full_faces.iter().step_by(stride).filter_map(|f| {
        let [a, b, c] = f.map(corner);
        let w = 0.5 * norm(cross(sub(b, a), sub(c, a)));
        let l = local(input.coarse_of[f[0] as usize]);
        (w > 0.0 && l != u32::MAX).then(|| Sample { p: scale(add(add(a, b), c), 1.0 / 3.0), w, vertex: l })
    });
    let system = System::assemble(samples, (&around_start, &around), &faces, &start);
    let mut delta = system.solve(&movable, &start);
    // Refuse moves that turn or squash a face; repeat until no face complains.
    loop {
        let mut reverted = false;
        for f in &faces {
            if f.iter().all(|&c| delta[c as usize] == [0.0; 3]) {
                continue;
            }
            let before = f.map(|c| start[c as usize]);
            let after = f.map(|c| add(start[c as usize], delta[c as usize]));
            if input.check.check(before, after).is_err() {
                for &c in f {
                    if delta[c as usize] != [0.0; 3] {
                        delta[c as usize] = [0.0; 3];
                        reverted = true;
                    }
                }
            }
        }
        if !reverted {
            break;
        }
    }
    let x: Vec<Vec3> = start.iter().zip(&delta).map(|(&p, &d)| add(p, d)).collect();
    vertices
        .iter()
        .zip(x.iter().zip(&start))
        .filter(|(_, (a, b))| a != b)
        .map(|(&v, (a, _))| (v, *a))
        .collect()
}

/// One coarse face's share of `E`.
struct Row {
    corners: [u32; 3],
    /// The corners' positions while the system is assembled (the matching reads them for
    /// every sample whose candidates include this face).
    points: [Vec3; 3],
    normal: Vec3,
    /// `sum w beta beta^T` over the face's samples.
    m: [[f64; 3]; 3],
    /// `sum w beta (n . p)`.
    r: [f64; 3],
}

/// The normal equations of `E`, per alive face: `M_t = sum w beta beta^T`, `r_t = sum w beta
/// (n_t . p)`, and the face's unit normal.
struct System {
    faces: Vec<Row>,
    /// `W_c`, the regulariser's weight per vertex.
    reg: Vec<f64>,
}

impl System {
    /// `around`: the faces around each coarse vertex (`around.1[around.0[l]..around.0[l + 1]]`
    /// for vertex `l`), each sample's candidates.
    fn assemble(
        samples: impl Iterator<Item = Sample>,
        around: (&[u32], &[u32]),
        faces: &[[u32; 3]],
        x: &[Vec3],
    ) -> Self {
        let mut rows: Vec<Row> = faces
            .iter()
            .map(|f| {
                let points = f.map(|v| x[v as usize]);
                let [a, b, c] = points;
                let normal = normalized(cross(sub(b, a), sub(c, a))).unwrap_or([0.0; 3]);
                Row { corners: *f, points, normal, m: [[0.0; 3]; 3], r: [0.0; 3] }
            })
            .collect();
        let (around_start, around) = around;
        for Sample { p, w, vertex } in samples {
            // The first face with the least distance, in the fan's order.
            let fan =
                &around[around_start[vertex as usize] as usize..around_start[vertex as usize + 1] as usize];
            let mut best: Option<(f64, u32, [f64; 3])> = None;
            for &fi in fan {
                let (d2, bary) = closest_on_triangle(p, rows[fi as usize].points);
                if best.is_none_or(|(least, _, _)| d2 < least) {
                    best = Some((d2, fi, bary));
                }
            }
            let Some((_, s, beta)) = best else { continue };
            let Row { normal, m, r, .. } = &mut rows[s as usize];
            let np = dot(*normal, p);
            for k in 0..3 {
                for l in 0..3 {
                    m[k][l] += w * beta[k] * beta[l];
                }
                r[k] += w * beta[k] * np;
            }
        }
        let mut reg = vec![0.0; x.len()];
        for row in &rows {
            for k in 0..3 {
                reg[row.corners[k] as usize] += MU * row.m[k][k];
            }
        }
        Self { faces: rows, reg }
    }

    /// `A delta` for the quadratic part of `E` around the current positions.
    fn apply(&self, movable: &[bool], d: &[Vec3], out: &mut [Vec3]) {
        for (o, (&di, &r)) in out.iter_mut().zip(d.iter().zip(&self.reg)) {
            *o = scale(di, r);
        }
        for Row { corners: f, normal: nt, m, .. } in &self.faces {
            let s = f.map(|c| dot(*nt, d[c as usize]));
            for k in 0..3 {
                let c = f[k] as usize;
                if movable[c] {
                    let g = m[k][0] * s[0] + m[k][1] * s[1] + m[k][2] * s[2];
                    out[c] = add(out[c], scale(*nt, g));
                }
            }
        }
    }

    /// The step `delta` from the quadric positions `x` (so `x = x0`, and the regulariser has
    /// no gradient there) minimising `E` (conjugate gradients; fixed vertices stay).
    fn solve(&self, movable: &[bool], x: &[Vec3]) -> Vec<Vec3> {
        let n = x.len();
        // b = -grad E at delta = 0.
        let mut b = vec![[0.0; 3]; n];
        for Row { corners: f, normal: nt, m, r, .. } in &self.faces {
            let s = f.map(|c| dot(*nt, x[c as usize]));
            for k in 0..3 {
                let c = f[k] as usize;
                let g = m[k][0] * s[0] + m[k][1] * s[1] + m[k][2] * s[2] - r[k];
                b[c] = sub(b[c], scale(*nt, g));
            }
        }
        for (bc, &m) in b.iter_mut().zip(movable) {
            if !m {
                *bc = [0.0; 3];
            }
        }
        // Block-Jacobi preconditioner: each vertex's own 3x3 block of `A`.
        let mut blocks = vec![[0.0; 6]; n];
        for (c, blk) in blocks.iter_mut().enumerate() {
            *blk = [self.reg[c], 0.0, 0.0, self.reg[c], 0.0, self.reg[c]];
        }
        for Row { corners: f, normal: nt, m, .. } in &self.faces {
            for k in 0..3 {
                let (blk, w) = (&mut blocks[f[k] as usize], m[k][k]);
                let [x, y, z] = *nt;
                for (e, v) in blk.iter_mut().zip([x * x, x * y, x * z, y * y, y * z, z * z]) {
                    *e += w * v;
                }
            }
        }
        let inverse: Vec<Option<SymAdjugate>> = blocks
            .iter()
            .zip(movable)
            .map(|(&blk, &m)| {
                let a = SymAdjugate::of(blk);
                (m && a.det > 0.0 && blk[0] > 0.0).then_some(a)
            })
            .collect();
        let precondition = |r: &[Vec3], z: &mut [Vec3]| {
            for ((zc, rc), a) in z.iter_mut().zip(r).zip(&inverse) {
                *zc = a.map_or([0.0; 3], |a| a.solve(*rc));
            }
        };
        let dotv = |u: &[Vec3], v: &[Vec3]| u.iter().zip(v).map(|(a, b)| dot(*a, *b)).sum::<f64>();
        let mut d = vec![[0.0; 3]; n];
        let mut r = b;
        let mut z = vec![[0.0; 3]; n];
        precondition(&r, &mut z);
        let mut p = z.clone();
        let mut ap = vec![[0.0; 3]; n];
        let mut rz = dotv(&r, &z);
        let stop = CG_TOLERANCE * CG_TOLERANCE * rz;
        for _ in 0..CG_MAX_ITERATIONS {
            if rz <= stop {
                break;
            }
            self.apply(movable, &p, &mut ap);
            let pap = dotv(&p, &ap);
            if pap <= 0.0 {
                break;
            }
            let alpha = rz / pap;
            for c in 0..n {
                d[c] = add(d[c], scale(p[c], alpha));
                r[c] = sub(r[c], scale(ap[c], alpha));
            }
            precondition(&r, &mut z);
            let rz_new = dotv(&r, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for c in 0..n {
                p[c] = add(z[c], scale(p[c], beta));
            }
        }
        d
    }
}
