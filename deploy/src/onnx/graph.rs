//! [`GraphBuilder`]: builds an ONNX graph node by node, naming values
//! `{prefix}` + a counter, with float and int64 initializers; and
//! [`ModelProto`] encoding and decoding with the IR version and opset set
//! explicitly ([`IR_VERSION`], [`OPSET`]).

use super::proto::*;
use prost::Message;

/// ONNX IR version of the files written (onnxruntime 1.31 refuses the IR
/// 14 that recent `onnx` writes by default; 8 is read by every runtime
/// this project checks against).
pub const IR_VERSION: i64 = 8;
/// The default-domain operator set the graphs use (Clip's bounds and
/// Slice's indices as inputs, ReduceSumSquare's axes as an attribute).
pub const OPSET: i64 = 17;

/// Grows one graph; values are named `{name}` as given or `v{k}`.
#[derive(Clone, Debug, Default)]
pub struct GraphBuilder {
    graph: GraphProto,
    next: usize,
}

fn attr_int(name: &str, i: i64) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        i,
        r#type: attribute_type::INT,
        ..Default::default()
    }
}

impl GraphBuilder {
    pub fn new(name: &str) -> Self {
        GraphBuilder {
            graph: GraphProto {
                name: name.into(),
                ..Default::default()
            },
            next: 0,
        }
    }

    /// A float input or output `[N, width]` (N symbolic) with its doc.
    fn value_info(name: &str, width: usize, doc: &str) -> ValueInfoProto {
        let dims = vec![
            Dimension {
                value: Some(dimension::Value::DimParam("N".into())),
            },
            Dimension {
                value: Some(dimension::Value::DimValue(width as i64)),
            },
        ];
        ValueInfoProto {
            name: name.into(),
            r#type: Some(TypeProto {
                tensor_type: Some(TensorTypeProto {
                    elem_type: data_type::FLOAT,
                    shape: Some(TensorShapeProto { dim: dims }),
                }),
            }),
            doc_string: doc.into(),
        }
    }

    /// Declares a graph input `[N, width]` f32.
    pub fn input(&mut self, name: &str, width: usize, doc: &str) -> String {
        self.graph.input.push(Self::value_info(name, width, doc));
        name.into()
    }

    /// Declares `value` a graph output named `name` `[N, width]` (an
    /// Identity node renames it).
    pub fn output(&mut self, value: &str, name: &str, width: usize, doc: &str) {
        self.node("Identity", &[value], vec![], Some(name));
        self.graph.output.push(Self::value_info(name, width, doc));
    }

    /// A float initializer of `shape`, `values` little-endian row-major.
    pub fn floats(&mut self, name: &str, shape: &[usize], values: &[f32]) -> String {
        assert_eq!(shape.iter().product::<usize>(), values.len(), "{name}");
        self.graph.initializer.push(TensorProto {
            dims: shape.iter().map(|&d| d as i64).collect(),
            data_type: data_type::FLOAT,
            name: name.into(),
            raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            ..Default::default()
        });
        name.into()
    }

    /// A 1-D int64 initializer (Slice indices).
    pub fn ints(&mut self, name: &str, values: &[i64]) -> String {
        self.graph.initializer.push(TensorProto {
            dims: vec![values.len() as i64],
            data_type: data_type::INT64,
            name: name.into(),
            raw_data: values.iter().flat_map(|v| v.to_le_bytes()).collect(),
            ..Default::default()
        });
        name.into()
    }

    /// Appends a node; its one output is `out` or a fresh name.
    pub fn node(
        &mut self,
        op: &str,
        inputs: &[&str],
        attribute: Vec<AttributeProto>,
        out: Option<&str>,
    ) -> String {
        let k = self.next;
        self.next += 1;
        let output = out.map_or_else(|| format!("v{k}"), str::to_string);
        self.graph.node.push(NodeProto {
            input: inputs.iter().map(|s| s.to_string()).collect(),
            output: vec![output.clone()],
            name: format!("{op}_{k}"),
            op_type: op.into(),
            attribute,
            domain: String::new(),
        });
        output
    }

    /// `Gemm(x, W, b)` with `transB = 1`: x Wᵀ + b for W `[out, in]`.
    pub fn gemm(&mut self, x: &str, w: &str, b: &str) -> String {
        self.node("Gemm", &[x, w, b], vec![attr_int("transB", 1)], None)
    }

    /// `Elu` with α = 1.
    pub fn elu(&mut self, x: &str) -> String {
        let alpha = AttributeProto {
            name: "alpha".into(),
            f: 1.0,
            r#type: attribute_type::FLOAT,
            ..Default::default()
        };
        self.node("Elu", &[x], vec![alpha], None)
    }

    /// A binary element-wise op (`Add`, `Sub`, `Mul`, `Div`, `Max`).
    pub fn binary(&mut self, op: &str, a: &str, b: &str) -> String {
        self.node(op, &[a, b], vec![], None)
    }

    /// `Slice(x, [start], [end], [axis])`.
    pub fn slice(&mut self, x: &str, axis: i64, start: i64, end: i64) -> String {
        let k = self.next;
        let s = self.ints(&format!("slice{k}.starts"), &[start]);
        let e = self.ints(&format!("slice{k}.ends"), &[end]);
        let a = self.ints(&format!("slice{k}.axes"), &[axis]);
        self.node("Slice", &[x, &s, &e, &a], vec![], None)
    }

    /// `Concat` along `axis`.
    pub fn concat(&mut self, xs: &[&str], axis: i64) -> String {
        self.node("Concat", xs, vec![attr_int("axis", axis)], None)
    }

    /// `ReduceSumSquare` over axis 1, kept (`[N, 1]`).
    pub fn row_sum_square(&mut self, x: &str) -> String {
        let axes = AttributeProto {
            name: "axes".into(),
            ints: vec![1],
            r#type: attribute_type::INTS,
            ..Default::default()
        };
        self.node(
            "ReduceSumSquare",
            &[x],
            vec![axes, attr_int("keepdims", 1)],
            None,
        )
    }

    /// `Clip(x, lo, hi)` with scalar bounds.
    pub fn clip(&mut self, x: &str, lo: f32, hi: f32) -> String {
        let k = self.next;
        let lo = self.floats(&format!("clip{k}.min"), &[], &[lo]);
        let hi = self.floats(&format!("clip{k}.max"), &[], &[hi]);
        self.node("Clip", &[x, &lo, &hi], vec![], None)
    }

    /// The finished graph.
    pub fn finish(self) -> GraphProto {
        self.graph
    }
}

/// A model around `graph`: IR [`IR_VERSION`], opset [`OPSET`], producer
/// `striker`, metadata entries in the given order.
pub fn model(graph: GraphProto, doc: &str, metadata: Vec<(String, String)>) -> ModelProto {
    ModelProto {
        ir_version: IR_VERSION,
        producer_name: "striker".into(),
        producer_version: env!("CARGO_PKG_VERSION").into(),
        domain: "striker".into(),
        model_version: 1,
        doc_string: doc.into(),
        graph: Some(graph),
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: OPSET,
        }],
        metadata_props: metadata
            .into_iter()
            .map(|(key, value)| StringStringEntryProto { key, value })
            .collect(),
    }
}

/// The file's bytes.
pub fn encode(model: &ModelProto) -> Vec<u8> {
    model.encode_to_vec()
}

/// Decodes a file's bytes.
pub fn decode(bytes: &[u8]) -> Result<ModelProto, prost::DecodeError> {
    ModelProto::decode(bytes)
}

/// A float initializer's values (`raw_data` little-endian or `float_data`).
pub fn float_values(t: &TensorProto) -> Option<Vec<f32>> {
    if t.data_type != data_type::FLOAT {
        return None;
    }
    if !t.raw_data.is_empty() {
        if !t.raw_data.len().is_multiple_of(4) {
            return None;
        }
        return Some(
            t.raw_data
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
                .collect(),
        );
    }
    Some(t.float_data.clone())
}
