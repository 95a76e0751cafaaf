//! The driver: [GH97]'s algorithm box, each step one named function.
//!
//! ```text
//! set up  normalise, lock non-manifold vertices, classify fans,        State::new
//!         vertex quadrics (faces + boundary penalties)
//! local   on large meshes, cell by cell up to a cost threshold         State::local_rounds
//! queue   one candidate per edge: placement and cost                   State::initial_queue, State::plan
//! loop    pop the cheapest current candidate                           Queue::pop
//!         refuse it if a guard fails, else collapse and record it      State::try_collapse
//!         re-queue the edges around the kept vertex                    State::requeue_around
//! until   the face target is reached or the queue is empty; refused edges get a new pass
//!         while the last pass made progress
//! polish  fit the survivors to the input surface                       State::polish
//! ```
//!
//! The set-up runs on rayon's pool and is joined in vertex order, so it gives the same bits at
//! any thread count; the loop is sequential, as every collapse changes what the next one sees.
//! Everything runs in a normalised frame (`setup::Frame`), so the result does not depend on
//! the mesh's scale. The equations and the reasons for the choices are in
//! `docs/decimation.md`.

use cubist_mesh::math::Vec3;
use cubist_mesh::{History, TriMesh};

use crate::guards::FaceCheck;
use crate::latency::Lookahead;
use crate::record::Recorder;
use crate::rounds::Local;
use crate::setup::{State, to_grid};
use crate::vertex::Vertex;
use crate::{Error, Params, Rejections, Report, StopReason};

/// A pass re-queues every edge refused in the previous one; passes stop when one makes no
/// collapse, or after this many (each costs one sweep over the edges, and past a few passes
/// the few collapses gained are not worth another sweep).
const MAX_PASSES: usize = 6;

/// Progress is reported every this many collapses.
pub(crate) const PROGRESS_EVERY: usize = 4096;

/// The result of [`decimate`].
#[derive(Debug, Clone)]
pub struct Decimated {
    /// The coarse mesh, numbered as [`History::coarse_vertices`] and
    /// [`History::coarse_faces`]: `history.coarse_mesh(input) == coarse`.
    pub coarse: TriMesh,
    /// Every collapse, in order, in the input's numbering.
    pub history: History,
    /// What was achieved.
    pub report: Report,
}

/// Decimates `mesh` by quadric edge collapses until `params`' target, recording every
/// collapse. `progress(done, planned)` is called every few thousand collapses with the
/// collapses made and the number the face target needs (an estimate: two faces per collapse).
///
/// Non-manifold vertices, vertices on non-manifold edges and the corners of faces with a
/// repeated vertex are locked (never collapsed), so any input is accepted; clean it first
/// ([`cubist_mesh::clean()`]) to let those regions simplify too.
///
/// # Errors
/// [`Error::NoTarget`] or [`Error::InvalidParameter`] for bad parameters,
/// [`Error::TooManyFaces`] past `u32::MAX / 3` faces.
pub fn decimate(
    mesh: &TriMesh,
    params: &Params,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decimated, Error> {
    let local = if params.exact_greedy { Local::NEVER } else { Local::DEFAULT };
    decimate_with(mesh, params, local, progress)
}

/// [`decimate`] with the local rounds' settings given.
pub(crate) fn decimate_with(
    mesh: &TriMesh,
    params: &Params,
    local: Local,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Decimated, Error> {
    params.validate()?;
    let n_faces = mesh.n_faces();
    if n_faces > (u32::MAX / 3) as usize {
        return Err(Error::TooManyFaces { n_faces });
    }
    let target = params.target_face_count(n_faces);
    let planned = n_faces.saturating_sub(target).div_ceil(2);
    let mut state = State::new(mesh, params);
    let locked_vertices = state.verts.iter().filter(|v| v.locked).count();
    let mut history = Recorder::new(planned);
    let mut rejected = Rejections::default();
    let mut faces_alive = n_faces;
    let mut passes = 0;
    let (local_rounds, mut left) =
        state.local_rounds(local, target, &mut faces_alive, &mut history, &mut rejected, &mut |n| {
            progress(n, planned)
        });
    let mut lookahead = Lookahead::default();
    let stop = loop {
        if faces_alive <= target {
            break StopReason::TargetReached;
        }
        passes += 1;
        // The first pass goes on from the candidates the local rounds left; later ones queue
        // every edge again, the refused ones included.
        let mut queue = left.take().unwrap_or_else(|| state.initial_queue());
        let before = history.len();
        while faces_alive > target {
            let Some(c) = queue.pop(|c| state.may_be_current(c), |c| state.is_current(c)) else { break };
            state.prefetch_upcoming(&queue, &mut lookahead);
            let deleted = state.try_collapse(c, &mut history, &mut rejected, |d| queue.push(d));
            faces_alive -= deleted;
            if deleted > 0 && history.len().is_multiple_of(PROGRESS_EVERY) {
                progress(history.len(), planned);
            }
        }
        if faces_alive > target && (history.len() == before || passes == MAX_PASSES) {
            break StopReason::NoValidCollapse;
        }
    };
    progress(history.len(), planned);
    let polished_vertices = if params.polish { state.polish(mesh, params, &mut history) } else { 0 };
    let coarse = state.coarse_mesh(&history.steps);
    // The records are completed once the state's memory is free for them.
    drop(state);
    let history = history.finish(mesh);
    let report = Report {
        input_faces: n_faces,
        target_faces: target,
        faces: coarse.n_faces(),
        vertices: coarse.n_vertices(),
        collapses: history.len(),
        max_error_rel: history.max_error().sqrt(),
        stop,
        passes,
        local_rounds,
        locked_vertices,
        rejected,
        polished_vertices,
    };
    debug_assert_eq!(report.faces, faces_alive);
    Ok(Decimated { coarse, history, report })
}

impl State<'_> {
    /// Fits the surviving vertices to the input surface (see the `polish` module) and writes
    /// the new positions into their last collapse records; returns how many moved.
    pub(crate) fn polish(&mut self, mesh: &TriMesh, params: &Params, history: &mut Recorder) -> usize {
        if history.steps.is_empty() {
            return 0;
        }
        let n = self.verts.len();
        let frame = self.frame;
        let to_frame = move |p: Vec3| frame.to_frame(p);
        // Backwards through the history: a removed vertex goes where its keeper goes in the end.
        let mut coarse_of: Vec<u32> = (0..n as u32).collect();
        for c in history.steps.iter().rev() {
            coarse_of[c.removed as usize] = coarse_of[c.kept as usize];
        }
        let (adj, verts) = (&self.adj, &self.verts);
        let faces_of = |v: usize| adj.faces_of(v);
        let movable = |v: usize| verts[v].last != Vertex::NEVER_KEPT && !verts[v].locked && !verts[v].pinned;
        let position = |v: usize| verts[v].pos;
        let input = crate::polish::Input {
            full: mesh.positions(),
            to_frame: &to_frame,
            full_faces: mesh.faces(),
            coarse_of: &coarse_of,
            faces: &self.faces,
            vertex_alive: &self.vertex_alive,
            faces_of: &faces_of,
            movable: &movable,
            position: &position,
            check: FaceCheck {
                cos_max_turn: crate::polish::MAX_TURN_DEG.to_radians().cos(),
                min_quality: params.min_quality,
            },
        };
        let moved = crate::polish::polish(&input);
        for &(v, p) in &moved {
            let (v, pos) = (v as usize, p.map(to_grid));
            let out = self.frame.to_input(pos);
            self.verts[v].pos = pos;
            history.steps[self.verts[v].last as usize].kept_after = out;
        }
        moved.len()
    }
}
