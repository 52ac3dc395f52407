//! ONNX files: the hand-written protobuf messages ([`proto`]) and a graph
//! builder over them ([`graph`]).

pub mod graph;
pub mod proto;

pub use graph::{GraphBuilder, IR_VERSION, OPSET, decode, encode, float_values, model};
pub use proto::ModelProto;
