//! The exported file run by tract-onnx: an inference engine written
//! independently of this crate, for the agreement checks and the cycle-time
//! benchmark.

use tract_onnx::prelude::*;

/// A file loaded by tract for a fixed batch size, with its run state
/// (kept between calls, as a control loop would).
pub struct TractPolicy {
    state: TypedSimpleState,
    inputs: Vec<usize>,
}

impl TractPolicy {
    /// Loads `bytes` with inputs of widths `inputs` (`obs`, then
    /// `ref_joint_pos` if the graph takes it) and `batch` rows.
    pub fn new(bytes: &[u8], inputs: &[usize], batch: usize) -> TractResult<Self> {
        let mut model = tract_onnx::onnx().model_for_read(&mut &bytes[..])?;
        for (k, &w) in inputs.iter().enumerate() {
            model = model.with_input_fact(k, f32::fact([batch, w]).into())?;
        }
        let state = model.into_optimized()?.into_runnable()?.spawn()?;
        Ok(TractPolicy {
            state,
            inputs: inputs.to_vec(),
        })
    }

    /// Runs row-major inputs; returns `action` and `joint_targets` row-major.
    pub fn run(&mut self, inputs: &[&[f32]]) -> TractResult<(Vec<f32>, Vec<f32>)> {
        let values: TVec<TValue> = inputs
            .iter()
            .zip(&self.inputs)
            .map(|(x, &w)| {
                let b = x.len() / w;
                Ok(tract_ndarray::Array2::from_shape_vec((b, w), x.to_vec())?
                    .into_tensor()
                    .into())
            })
            .collect::<TractResult<_>>()?;
        let out = self.state.run(values)?;
        let flat = |t: &TValue| -> TractResult<Vec<f32>> {
            Ok(t.to_plain_array_view::<f32>()?.iter().copied().collect())
        };
        Ok((flat(&out[0])?, flat(&out[1])?))
    }
}
