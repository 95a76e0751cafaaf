//! [`Stage`]: the steps of the pipeline, their order, what each reads, and the version of
//! each one's cached format.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// One step of the pipeline. The order of the variants is the run order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Read the input file.
    Load,
    /// Weld, drop degenerate and duplicate faces and unreferenced vertices.
    Clean,
    /// Quadric decimation with a collapse history.
    Decimate,
    /// Cubic stylization of the coarse mesh.
    Stylize,
    /// Affine progressive-mesh upsampling back to the full mesh.
    Upsample,
    /// The optional full-resolution refinement: a few warm-started stylization iterations on
    /// the full mesh (runs only with `[refine] iterations > 0`).
    Refine,
    /// Write the result file (never cached: its output is the file).
    Write,
}

impl Stage {
    /// Every stage, in run order.
    pub const ALL: [Stage; 7] = [
        Stage::Load,
        Stage::Clean,
        Stage::Decimate,
        Stage::Stylize,
        Stage::Upsample,
        Stage::Refine,
        Stage::Write,
    ];

    /// The stage's name as used in configs, flags and cache paths.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Load => "load",
            Stage::Clean => "clean",
            Stage::Decimate => "decimate",
            Stage::Stylize => "stylize",
            Stage::Upsample => "upsample",
            Stage::Refine => "refine",
            Stage::Write => "write",
        }
    }

    /// Position in [`Stage::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The stages whose outputs this one reads, the one whose mesh it transforms first (see
    /// [`crate::Spec::deps`] for a stage that does not run).
    pub fn deps(self) -> &'static [Stage] {
        match self {
            Stage::Load => &[],
            Stage::Clean => &[Stage::Load],
            Stage::Decimate => &[Stage::Clean],
            Stage::Stylize => &[Stage::Decimate],
            // The history, the coarse rest mesh and the stylized coarse positions.
            Stage::Upsample => &[Stage::Decimate, Stage::Stylize],
            // The upsampled positions, and the full rest mesh (the cleaned input).
            Stage::Refine => &[Stage::Upsample, Stage::Clean],
            Stage::Write => &[Stage::Refine],
        }
    }

    /// Whether the stage's output goes to the cache. Not the load stage's: parsing the input
    /// again is faster than reading a copy of it back (the input's content hash is in every
    /// key, so the parse gives the same mesh), and not the write stage's, whose output is the
    /// file.
    pub fn is_cached(self) -> bool {
        !matches!(self, Stage::Load | Stage::Write)
    }

    /// The stages whose outputs a cached entry of this one is decoded against: an entry holds
    /// only what its inputs do not (an unchanged clean refers to the input; the decimation's
    /// records and the full-resolution results take their rest positions or faces from the
    /// cleaned mesh), which keeps the cache at a fraction of the input's size per stage.
    pub fn decode_deps(self) -> &'static [Stage] {
        match self {
            Stage::Clean => &[Stage::Load],
            Stage::Decimate | Stage::Upsample | Stage::Refine => &[Stage::Clean],
            Stage::Load | Stage::Stylize | Stage::Write => &[],
        }
    }

    /// Version of the stage's cached payload *and* of its algorithm's output: bump it when
    /// the payload layout changes or when the stage's crate changes what it computes for the
    /// same parameters, so old entries are never read as new results.
    pub fn format_version(self) -> u32 {
        match self {
            Stage::Load => 1,
            Stage::Clean => 2,
            Stage::Decimate => 2,
            Stage::Stylize => 1,
            Stage::Upsample => 2,
            Stage::Refine => 1,
            Stage::Write => 1,
        }
    }
}

impl fmt::Display for Stage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Stage {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        Stage::ALL.into_iter().find(|st| st.name() == s).ok_or_else(|| {
            let names: Vec<_> = Stage::ALL.iter().map(|s| s.name()).collect();
            format!("unknown stage '{s}' (expected one of {})", names.join(", "))
        })
    }
}
