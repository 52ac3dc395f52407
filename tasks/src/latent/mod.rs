//! Stage II: the latent motion space. A tracker (the teacher) is distilled
//! into an encoder `E(z | o)`, a decoder `D(a | s, ẑ)` and a
//! state-conditioned prior `P(z | s)` over a `d`-dimensional latent whose
//! decoder input is normalised onto the unit hypersphere (RoboStriker
//! §III-B, after PULSE). Later stages explore in that bounded space and
//! act through the frozen decoder.
//!
//! - [`LatentModel`], [`LatentManifest`], [`LatentWorkspace`]: the three
//!   networks, the normaliser, their shapes and checkpoint format.
//! - [`LatentPolicy`]: latent command (or a residual on a prior sample) →
//!   frozen decoder → joint targets; the seam of every later stage.
//! - [`latent_snapshot`] / [`latent_from_snapshot`]: the model as the
//!   policy snapshot a distillation learner broadcasts.
//! - [`TeacherLabelled`]: a tracker whose observation carries the frozen
//!   teacher's action, for online DAgger (the learner's `distill` job).
//!
//! Training (the DAgger loss and its backward) lives in the learner.

mod labelled;
mod model;
mod policy;
mod snapshot;

pub use labelled::{LabelError, TeacherLabelled};
pub use model::{
    LOG_STD_MAX, LOG_STD_MIN, LatentLoadError, LatentManifest, LatentModel, LatentWorkspace,
};
pub use policy::LatentPolicy;
pub use snapshot::{
    LATENT_KIND, LatentArch, POLICY_KIND_KEY, apply_latent_snapshot, is_latent,
    latent_from_snapshot, latent_snapshot,
};
