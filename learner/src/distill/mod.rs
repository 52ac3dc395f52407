//! Stage II: distilling a tracker into the latent motion space
//! ([`striker_tasks::latent`]) by online DAgger.
//!
//! - [`DistillConfig`]: the `[distill]` section (latent dimension, network
//!   widths, λ_prior and its anneal, buffer, teacher forcing).
//! - [`Dagger`]: the learning half of online DAgger (on-policy error,
//!   aggregation buffer, normaliser, gradient steps), shared by the local
//!   job and the learner service's `distill` task.
//! - [`Student`]: the loss `‖a* − â‖² + λ KL(E ‖ P)` and its gradient step.
//! - [`distill`]: the local job (`striker train distill`), with a run
//!   folder like `striker train tracker`'s.
//! - [`thesis`]: random strategies through the decoder against random
//!   joint targets (`striker eval distill`).

mod config;
mod dagger;
mod job;
mod student;
pub mod thesis;

pub use config::{DistillConfig, DistillConfigError};
pub use dagger::{Dagger, DaggerLog};
pub use job::{
    DistillLog, DistillOptions, DistillProgress, DistillSummary, Teacher, distill, manifest, plot,
    student_tracker,
};
pub use student::{StepLog, Student};
