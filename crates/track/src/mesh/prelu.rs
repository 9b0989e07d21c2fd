//! MediaPipe's per-channel PReLU as one tract operation. The face-mesh and iris models apply a PReLU
//! (ONNX `PRelu`, `y = x` for `x >= 0`, `y = alpha_c x` otherwise, one `alpha` a channel) after most
//! convolutions and residual additions; tract-onnx expands each into three whole-tensor operations
//! (a multiplication, a comparison and a select), each reading and writing the feature map. [`fuse`]
//! finds that expansion in a decluttered model and replaces it by [`ChannelPrelu`], which applies the
//! activation in one pass, in place when tract hands it the only reference to its input.

use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::logic::Iff;
use tract_onnx::tract_core::{as_op, op_as_typed_op, op_out_of_plan};

/// PReLU on an NCHW (or any `[N, C, ...]`) f32 tensor with one slope a channel.
#[derive(Clone, Debug, Hash, PartialEq, Eq)]
pub struct ChannelPrelu {
    /// The slopes, one a channel (axis 1 of the input).
    pub alpha: Arc<Tensor>,
}

impl ChannelPrelu {
    /// Applies the activation to `data`, laid out `[N, C, inner]` with `C = alpha.len()`.
    pub fn apply(alpha: &[f32], inner: usize, data: &mut [f32]) {
        let channels = alpha.len().max(1);
        if inner == 0 {
            return;
        }
        for (k, plane) in data.chunks_exact_mut(inner).enumerate() {
            let a = alpha[k % channels];
            for v in plane {
                *v = if *v < 0.0 { *v * a } else { *v };
            }
        }
    }
}

impl Op for ChannelPrelu {
    fn name(&self) -> StaticName {
        "ChannelPrelu".into()
    }

    op_as_typed_op!();
}

impl EvalOp for ChannelPrelu {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let input = args_1!(inputs);
        let mut t = input.into_tensor();
        let inner = t.shape().iter().skip(2).product();
        let alpha = self.alpha.try_as_plain_ram()?;
        let mut data = t.try_as_plain_ram_mut()?;
        Self::apply(alpha.as_slice::<f32>()?, inner, data.as_slice_mut::<f32>()?);
        Ok(tvec!(t.into_tvalue()))
    }
}

impl TypedOp for ChannelPrelu {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        Ok(tvec!(inputs[0].without_value()))
    }

    as_op!();
}

/// The slopes of a constant of shape `[1, C, 1, ...]` for an input `[N, C, ...]`, or `None`.
fn channel_slopes(model: &TypedModel, input: OutletId, slope: OutletId) -> TractResult<Option<Tensor>> {
    let x = model.outlet_fact(input)?;
    let Some(k) = model.outlet_fact(slope)?.konst.clone() else {
        return Ok(None);
    };
    let Some(shape) = x.shape.as_concrete() else {
        return Ok(None);
    };
    if x.datum_type != f32::datum_type() || k.datum_type() != f32::datum_type() || shape.len() < 2 {
        return Ok(None);
    }
    let channels = shape[1];
    let ks = k.shape();
    let per_channel =
        ks.len() == shape.len() && ks[1] == channels && ks.iter().enumerate().all(|(i, &d)| i == 1 || d == 1);
    if !per_channel {
        return Ok(None);
    }
    Ok(Some(k.into_tensor().into_shape(&[channels])?))
}

/// Whether `op` is a binary comparison (tract-onnx's `0 > x` test).
fn is_comparison(op: &dyn TypedOp) -> bool {
    let name = op.as_op().name();
    ["Greater", "Less", "GT", "LT"].iter().any(|s| name.contains(s))
}

/// Replaces every `Iff(cmp(0, x), x * alpha, x)` of a per-channel `alpha` by [`ChannelPrelu`]; returns
/// how many were replaced. The model is decluttered afterwards, so the operations left without a
/// consumer go.
pub fn fuse(model: &mut TypedModel) -> TractResult<usize> {
    let mut fused = 0;
    loop {
        let mut patch = None;
        for node in model.nodes() {
            if node.op_as::<Iff>().is_none() || node.inputs.len() != 3 {
                continue;
            }
            let (test, product, x) = (node.inputs[0], node.inputs[1], node.inputs[2]);
            let test_node = model.node(test.node);
            if !is_comparison(test_node.op.as_ref()) || !test_node.inputs.contains(&x) {
                continue;
            }
            let mul = model.node(product.node);
            if !mul.op.as_op().name().contains("Mul") || mul.inputs.len() != 2 {
                continue;
            }
            let slope = match (mul.inputs[0] == x, mul.inputs[1] == x) {
                (true, false) => mul.inputs[1],
                (false, true) => mul.inputs[0],
                _ => continue,
            };
            let Some(alpha) = channel_slopes(model, x, slope)? else {
                continue;
            };
            let op = ChannelPrelu { alpha: alpha.into_arc_tensor() };
            patch = Some(TypedModelPatch::replace_single_op(model, node, &[x], op)?);
            break;
        }
        match patch {
            Some(p) => {
                p.apply(model)?;
                fused += 1;
            }
            None => break,
        }
    }
    Ok(fused)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_values_take_their_channel_slope() {
        // [N = 2, C = 2, inner = 2]
        let alpha = [0.5, -2.0];
        let mut d = vec![1.0, -1.0, 2.0, -4.0, -3.0, 3.0, 0.0, -0.5];
        ChannelPrelu::apply(&alpha, 2, &mut d);
        assert_eq!(d, vec![1.0, -0.5, 2.0, 8.0, -1.5, 3.0, 0.0, 1.0]);
    }

    /// Every PReLU of the face-mesh and iris models is fused, and the fused model's outputs are
    /// tract's own on the same input.
    #[test]
    fn fusing_keeps_the_models_outputs() {
        let dir = super::super::default_model_dir();
        for (file, side, prelus) in [("face_landmark.onnx", 192, 23), ("iris_landmark.onnx", 64, 53)] {
            let typed = tract_onnx::onnx()
                .model_for_path(dir.join(file))
                .and_then(|m| m.into_typed())
                .and_then(|m| m.into_decluttered())
                .unwrap();
            let mut fused = typed.clone();
            assert_eq!(fuse(&mut fused).unwrap(), prelus, "{file}");
            let input: Vec<f32> = (0..side * side * 3).map(|i| ((i * 37) % 251) as f32 / 251.0).collect();
            let x = Tensor::from_shape(&[1, side, side, 3], &input).unwrap();
            let run = |m: TypedModel| {
                let plan = m.into_optimized().unwrap().into_runnable().unwrap();
                let out = plan.run(tvec!(x.clone().into())).unwrap();
                out.iter()
                    .map(|t| t.try_as_plain_ram().unwrap().as_slice::<f32>().unwrap().to_vec())
                    .collect::<Vec<_>>()
            };
            let (a, b) = (run(typed), run(fused));
            assert_eq!(a.len(), b.len());
            for (a, b) in a.iter().zip(&b) {
                let worst = a.iter().zip(b).map(|(p, q)| (p - q).abs()).fold(0.0, f32::max);
                assert!(worst < 1e-3, "{file}: outputs differ by {worst}");
            }
        }
    }
}
