//! One collapse: the guards, the collapse itself with its history record, and the
//! re-queueing of the edges around the kept vertex.

use cubist_mesh::RemovedFace;
use cubist_mesh::math::{add, scale};

use crate::Rejections;
use crate::branch_free::{Compact, corner_of, holds};
use crate::guards::{self, Guard};
use crate::plan::{Placement, Plan};
use crate::queue::Candidate;
use crate::record::{Recorder, Step};
use crate::setup::State;

impl State<'_> {
    /// Collapses candidate `c` if every guard passes, and then hands the new candidates of the
    /// edges around the kept vertex to `push`; returns the number of faces deleted (0 when
    /// refused, the guard counted in `rejected`).
    pub(crate) fn try_collapse(
        &mut self,
        c: Candidate,
        history: &mut Recorder,
        rejected: &mut Rejections,
        push: impl FnMut(Candidate),
    ) -> usize {
        match self.evaluate(c.a(), c.b()) {
            Ok((kept, removed, plan)) => {
                let deleted = self.collapse(kept, removed, &plan, history);
                self.requeue_around(kept, push);
                deleted
            }
            Err(g) => {
                count(rejected, g);
                0
            }
        }
    }

    /// Runs every guard on collapsing `(a, b)`; on success, which endpoint is kept, which
    /// removed, and the plan.
    pub(crate) fn evaluate(&mut self, a: u32, b: u32) -> Result<(u32, u32, Plan), Guard> {
        let (ai, bi) = (a as usize, b as usize);
        self.touch_surroundings(a, b);
        // Branch-free tests on the corners, here and below (see `branch_free`).
        let n_shared =
            self.adj.faces_of(ai).iter().map(|&fi| holds(self.faces[fi as usize], b) as usize).sum();
        if guards::is_boundary_bridge(n_shared, self.verts[ai].boundary, self.verts[bi].boundary) {
            return Err(Guard::BoundaryBridge);
        }
        let (deg_a, deg_b) = (self.adj.degree(ai), self.adj.degree(bi));
        if guards::closes_tetrahedron(deg_a, deg_b, n_shared) {
            return Err(Guard::Tetrahedron);
        }
        if !guards::link_condition(&self.adj, &self.faces, &mut self.verts, &mut self.marks, a, b, n_shared) {
            return Err(Guard::Link);
        }
        let Some(plan) = self.plan(a, b) else { return Err(Guard::ErrorLimit) };
        if plan.quadric.weight > 0.0 && plan.cost > self.max_error2 * plan.quadric.weight {
            return Err(Guard::ErrorLimit);
        }
        // The faces that survive with a moved corner: those of `a` without `b` and of `b`
        // without `a`, listed first with the place of the moving corner.
        let mut moved = Compact::new(&mut self.moved, deg_a + deg_b);
        for (v, other) in [(a, b), (b, a)] {
            for &fi in self.adj.faces_of(v as usize) {
                let f = self.faces[fi as usize];
                moved.push((fi, corner_of(f, v)), !holds(f, other));
            }
        }
        let n = moved.len();
        for &(fi, k) in &self.moved[..n] {
            let f = self.faces[fi as usize];
            let before = f.map(|c| self.verts[c as usize].pos);
            let mut after = before;
            after[k] = plan.position;
            self.face_check.check(before, after)?;
        }
        // Keep the endpoint with the larger fan (fewer corners to rename), a pinned one
        // always; ties keep the smaller index.
        let keep_a = match (self.verts[ai].pinned, self.verts[bi].pinned) {
            (true, _) => true,
            (_, true) => false,
            _ => deg_a >= deg_b,
        };
        Ok(if keep_a { (a, b, plan) } else { (b, a, plan) })
    }

    /// Collapses `removed` into `kept` at the plan's position, records it, and returns the
    /// number of faces deleted.
    pub(crate) fn collapse(&mut self, kept: u32, removed: u32, plan: &Plan, history: &mut Recorder) -> usize {
        let (ki, ri) = (kept as usize, removed as usize);
        self.fan.clear();
        self.fan.extend_from_slice(self.adj.faces_of(ri));
        self.removed_faces.clear();
        self.renamed.clear();
        // Arithmetic rather than searches with an early exit (see `branch_free`): `removed` is
        // a corner of each face of its fan (the lists are exact), and the faces on the edge
        // hold `kept` and `removed` once each, so their third corner is what the XOR of the
        // three leaves.
        for &fi in &self.fan {
            let f = self.faces[fi as usize];
            if holds(f, kept) {
                self.removed_faces.push(RemovedFace { face: fi, corners: f });
            } else {
                let k = corner_of(f, removed);
                self.faces[fi as usize][k] = kept;
                self.renamed.push(fi * 3 + k as u32);
            }
        }
        for r in &self.removed_faces {
            self.face_alive[r.face as usize] = false;
            let [c0, c1, c2] = r.corners;
            self.adj.remove((c0 ^ c1 ^ c2 ^ kept ^ removed) as usize, r.face);
        }
        // The lists are exact, so the faces to drop from the two fans are the ones just
        // deleted (two, one on a boundary): a search of those instead of a random read of
        // `face_alive` per face, and no counting pass.
        self.gone.clear();
        self.gone.extend(self.removed_faces.iter().map(|r| r.face));
        self.adj.merge(ki, ri, &self.gone);

        let (a, b) = if kept < removed { (ki, ri) } else { (ri, ki) };
        let at = |v: usize| self.output_position(v, &history.steps);
        let new_out = match plan.placement {
            Placement::A => at(a),
            Placement::B => at(b),
            Placement::Mid => scale(add(at(a), at(b)), 0.5),
            Placement::Optimal(p) => self.frame.to_input(p),
        };
        let error = if plan.quadric.weight > 0.0 { plan.cost / plan.quadric.weight } else { 0.0 };
        self.verts[ki].last = history.len() as u32;
        let deleted = self.removed_faces.iter().map(|r| r.face);
        history.push(Step { kept, removed, kept_after: new_out, error }, deleted, &self.renamed);
        self.verts[ki].pos = plan.position;
        self.verts[ki].q = plan.quadric;
        self.verts[ki].boundary |= self.verts[ri].boundary;
        self.vertex_alive[ri] = false;
        self.adj.bump_version(ki);
        self.adj.bump_version(ri);
        self.removed_faces.len()
    }

    /// Queues the edges around `v` afresh (their costs changed with `v`'s quadric and position).
    /// The candidates go to `push`.
    pub(crate) fn requeue_around(&mut self, v: u32, push: impl FnMut(Candidate)) {
        // The distinct neighbours in fan order (of first appearance), deduplicated by marks in
        // the vertex records, which `candidates_to` reads next anyway. Without a branch on
        // whether a corner was seen before (see `branch_free`).
        self.marks.clear(&mut self.verts);
        let mut fresh = Compact::new(&mut self.neighbours, 3 * self.adj.degree(v as usize));
        for &fi in self.adj.faces_of(v as usize) {
            for &u in &self.faces[fi as usize] {
                fresh.push(u, (u != v) & self.marks.insert(&mut self.verts, u));
            }
        }
        let n = fresh.len();
        self.candidates_to(v, &self.neighbours[..n], push);
    }
}

fn count(r: &mut Rejections, g: Guard) {
    match g {
        Guard::Link => r.link += 1,
        Guard::BoundaryBridge => r.boundary_bridge += 1,
        Guard::Tetrahedron => r.tetrahedron += 1,
        Guard::NormalFlip => r.normal_flip += 1,
        Guard::Sliver => r.sliver += 1,
        Guard::ErrorLimit => r.error_limit += 1,
    }
}
