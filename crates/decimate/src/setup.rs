//! The set-up: the normalised frame, the vertex records with their fans classified, and the
//! vertex quadrics [GH97, sections 5 and 6.2].

use cubist_mesh::geometry::Aabb;
use cubist_mesh::math::{Vec3, add, cross, dot, normalized, scale, sub};
use cubist_mesh::{FanScratch, RemovedFace, TriMesh};
use rayon::prelude::*;

use crate::Params;
use crate::adjacency::Adjacency;
use crate::guards::{FaceCheck, Marks};
use crate::latency::PREFETCH_FROM;
use crate::quadric::Quadric;
use crate::queue::{Candidate, Queue};
use crate::record::Step;
use crate::vertex::Vertex;

/// Grid of the normalised frame, in bounding-box diagonals (see the module doc). `2^-40` is
/// about 1e-12: far below any feature a scan resolves, far above the ~1e-16 perturbation a
/// scaling leaves in normalised coordinates.
pub(crate) const FRAME_GRID: f64 = 1.0 / (1u64 << 40) as f64;

/// The mesh being decimated, in full numbering, and everything the loop needs.
pub(crate) struct State<'m> {
    /// Per-vertex working data, one cache-line pair per vertex.
    pub(crate) verts: Vec<Vertex>,
    /// The input's positions (input units), where the vertices no collapse kept still are.
    pub(crate) input: &'m [Vec3],
    pub(crate) faces: Vec<[u32; 3]>,
    pub(crate) face_alive: Vec<bool>,
    pub(crate) vertex_alive: Vec<bool>,
    pub(crate) adj: Adjacency,
    pub(crate) marks: Marks,
    pub(crate) optimal_placement: bool,
    pub(crate) face_check: FaceCheck,
    pub(crate) max_error2: f64,
    pub(crate) frame: Frame,
    /// Whether the set-up's sweeps and the pops prefetch ahead (see [`PREFETCH_FROM`]).
    pub(crate) prefetch_ahead: bool,
    // Scratch, reused by every collapse.
    pub(crate) neighbours: Vec<u32>,
    /// The faces a collapse moves a corner of, and where that corner is in each.
    pub(crate) moved: Vec<(u32, usize)>,
    pub(crate) fan: Vec<u32>,
    pub(crate) removed_faces: Vec<RemovedFace>,
    pub(crate) gone: Vec<u32>,
    pub(crate) renamed: Vec<u32>,
}

/// Rounds a normalised coordinate to the frame grid (ties away from zero).
#[inline]
pub(crate) fn to_grid(x: f64) -> f64 {
    (x / FRAME_GRID).round() * FRAME_GRID
}

/// The normalised frame (see the module doc): the bounding box's centre and diagonal.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame {
    center: Vec3,
    diag: f64,
}

impl Frame {
    pub(crate) fn of(mesh: &TriMesh) -> Self {
        match Aabb::of(mesh.positions()) {
            Some(b) if b.diagonal() > 0.0 => Self { center: b.center(), diag: b.diagonal() },
            _ => Self { center: [0.0; 3], diag: 1.0 },
        }
    }

    /// A position in the input's units, in the frame, on its grid.
    #[inline]
    pub(crate) fn to_frame(self, p: Vec3) -> Vec3 {
        // Listed, not mapped: `array::map` compiled to a call here.
        let [x, y, z] = scale(sub(p, self.center), 1.0 / self.diag);
        [to_grid(x), to_grid(y), to_grid(z)]
    }

    /// A position in the frame, in the input's units.
    #[inline]
    pub(crate) fn to_input(self, p: Vec3) -> Vec3 {
        add(scale(p, self.diag), self.center)
    }
}

impl<'m> State<'m> {
    /// The decimator's state before the first collapse: frame, locks, fans, quadrics.
    pub(crate) fn new(mesh: &'m TriMesh, params: &Params) -> Self {
        let n = mesh.n_vertices();
        let faces = mesh.faces().to_vec();
        let frame = Frame::of(mesh);
        let positions = mesh.positions();
        let pos: Vec<Vec3> =
            (0..n).into_par_iter().with_min_len(1024).map(|v| frame.to_frame(positions[v])).collect();
        // Faces with a repeated corner have no edges to collapse; they are kept as they are and
        // their corners locked.
        let mut locked = vec![false; n];
        for f in faces.iter().filter(|f| repeated(f)) {
            for &v in f {
                locked[v as usize] = true;
            }
        }
        let adj = Adjacency::new(n, &faces, |fi| repeated(&faces[fi]));
        let mut verts = classify_vertices(&adj, &faces, &pos, &locked, params.lock_boundary);
        fill_face_quadrics(&mut verts, &faces, &pos);
        fill_boundary_quadrics(&mut verts, &adj, &faces, params.boundary_weight);
        let turn = params.max_normal_turn_deg.to_radians().cos();
        Self {
            input: positions,
            verts,
            face_alive: vec![true; faces.len()],
            faces,
            vertex_alive: vec![true; n],
            adj,
            marks: Marks::default(),
            optimal_placement: params.optimal_placement,
            face_check: FaceCheck { cos_max_turn: turn, min_quality: params.min_quality },
            max_error2: params.max_error_rel.map_or(f64::INFINITY, |e| e * e),
            frame,
            prefetch_ahead: n >= PREFETCH_FROM,
            neighbours: Vec::new(),
            moved: Vec::new(),
            fan: Vec::new(),
            removed_faces: Vec::new(),
            gone: Vec::new(),
            renamed: Vec::new(),
        }
    }

    /// One candidate per collapsible edge of the current mesh, from its smaller endpoint, in
    /// vertex order. Blocks of vertices are planned in parallel and joined in order, so the
    /// queue is the same at any thread count.
    pub(crate) fn initial_queue(&self) -> Queue {
        const BLOCK: usize = 4096;
        let n = self.verts.len();
        let blocks: Vec<Vec<Candidate>> = (0..n.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                // A closed mesh has three edges per vertex.
                let mut out = Vec::with_capacity(3 * BLOCK);
                let mut neighbours = Vec::new();
                for v in b * BLOCK..n.min((b + 1) * BLOCK) {
                    self.edges_above(v as u32, &mut neighbours, |c| out.push(c));
                }
                out
            })
            .collect();
        Queue::from_blocks(&blocks)
    }

    /// The surviving vertices and faces in increasing full index; `steps` are the collapses
    /// made.
    pub(crate) fn coarse_mesh(&self, steps: &[Step]) -> TriMesh {
        // Surviving faces only name surviving vertices, and every position is finite (input
        // positions, midpoints of them, or checked minimisers mapped back).
        let positions: Vec<Vec3> = (0..self.verts.len()).map(|v| self.output_position(v, steps)).collect();
        cubist_mesh::history::compact_level(&positions, &self.vertex_alive, &self.faces, &self.face_alive)
    }

    /// `v`'s position in the input's units, given the collapses made.
    #[inline]
    pub(crate) fn output_position(&self, v: usize, steps: &[Step]) -> Vec3 {
        match self.verts[v].last {
            Vertex::NEVER_KEPT => self.input[v],
            i => steps[i as usize].kept_after,
        }
    }
}

/// A face with a repeated corner.
fn repeated(f: &[u32; 3]) -> bool {
    f[0] == f[1] || f[1] == f[2] || f[0] == f[2]
}

/// Each vertex record on its own, in parallel: position and flags from the fan's
/// classification (a non-manifold fan or a corner of a face with a repeated index is locked).
fn classify_vertices(
    adj: &Adjacency,
    faces: &[[u32; 3]],
    pos: &[Vec3],
    locked: &[bool],
    lock_boundary: bool,
) -> Vec<Vertex> {
    (0..pos.len())
        .into_par_iter()
        .with_min_len(1024)
        .map_init(FanScratch::default, |fan, v| {
            let shape = fan.classify(v as u32, adj.faces_of(v), faces);
            Vertex {
                pos: pos[v],
                locked: locked[v] || !shape.is_manifold(),
                boundary: shape.boundary,
                pinned: lock_boundary && shape.boundary,
                last: Vertex::NEVER_KEPT,
                ..Vertex::default()
            }
        })
        .collect()
}

/// Adds each face's quadric (its plane weighted by its area [GH97, section 6.2]) to its
/// corners, in face order: each vertex sums its faces in increasing order, the same bits at
/// any thread count.
fn fill_face_quadrics(verts: &mut [Vertex], faces: &[[u32; 3]], pos: &[Vec3]) {
    for f in faces.iter().filter(|f| !repeated(f)) {
        if let Some(fq) = face_quadric(f.map(|c| pos[c as usize])) {
            for &c in f {
                verts[c as usize].q.add(&fq);
            }
        }
    }
}

/// The area-weighted plane quadric of a face [GH97, section 6.2]; `None` for a degenerate face.
#[inline]
fn face_quadric([p0, p1, p2]: [Vec3; 3]) -> Option<Quadric> {
    let twice = cross(sub(p1, p0), sub(p2, p0));
    let nrm = normalized(twice)?;
    Some(Quadric::plane(nrm, -dot(nrm, p0), 0.5 * dot(twice, twice).sqrt()))
}

/// Adds the boundary penalty quadric of each boundary edge to both its endpoints [GH97,
/// section 6.2]: the plane through the edge perpendicular to its face, weighted by
/// `boundary_weight |e|^2`. Each edge once, from its smaller endpoint.
fn fill_boundary_quadrics(verts: &mut [Vertex], adj: &Adjacency, faces: &[[u32; 3]], boundary_weight: f64) {
    let mut fan = FanScratch::default();
    for v in 0..verts.len() {
        if !verts[v].boundary {
            continue;
        }
        fan.classify(v as u32, adj.faces_of(v), faces);
        for &(u, count, li) in fan.edges() {
            if count != 1 || (u as usize) < v {
                continue;
            }
            let [p0, p1, p2] = faces[adj.faces_of(v)[li as usize] as usize].map(|c| verts[c as usize].pos);
            let (pv, pu) = (verts[v].pos, verts[u as usize].pos);
            let e = sub(pu, pv);
            if let Some(m) = normalized(cross(sub(p1, p0), sub(p2, p0)))
                .and_then(|face_normal| normalized(cross(e, face_normal)))
            {
                let q = Quadric::plane(m, -dot(m, pv), boundary_weight * dot(e, e));
                verts[v].q.add(&q);
                verts[u as usize].q.add(&q);
            }
        }
    }
}
