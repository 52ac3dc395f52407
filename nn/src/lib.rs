pub mod activation;
pub mod error;
pub mod init;
pub mod linear;
pub mod mlp;
pub mod par;
pub mod params;

pub use activation::Activation;
pub use error::{CheckpointError, NonFiniteError};
pub use init::Init;
pub use linear::Linear;
pub use mlp::{Mlp, MlpArch, MlpBuilder, MlpWorkspace};
pub use par::Threading;
pub use params::{Params, TensorInfo};
