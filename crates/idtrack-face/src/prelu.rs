//! A single-pass PReLU for tract's ONNX loader.
//!
//! tract-onnx expands ONNX `PRelu` into three broadcasting ops (`x * alpha`, `x > 0`, select),
//! each a full pass over the activation through ndarray's generic `Zip`. The MTCNN nets have a
//! PReLU after every convolution, so that expansion costs a good share of their time. When the
//! slope is a constant along one axis (one slope per channel, as in every net here), this op does
//! the same in one in-place pass; otherwise the original expansion is wired.

use tract_onnx::prelude::*;
use tract_onnx::tract_hir::internal::*;

/// PReLU with one constant slope per index of `axis`: `x < 0 ? x * alpha[c] : x`.
#[derive(Debug, Clone, Hash, PartialEq, Eq)]
pub struct ChannelPrelu {
    axis: usize,
    /// Slopes as `f32` bit patterns (so that the op can be hashed).
    alpha: Vec<u32>,
}

impl ChannelPrelu {
    fn apply(&self, v: &mut [f32], shape: &[usize]) {
        let c = shape[self.axis];
        let inner: usize = shape[self.axis + 1..].iter().product();
        let alpha: Vec<f32> = self.alpha.iter().map(|b| f32::from_bits(*b)).collect();
        // Branch-free selects so that both loops vectorise.
        if inner <= 1 {
            // Channels last (NHWC): one row of slopes per pixel.
            for row in v.chunks_exact_mut(c) {
                for (x, &a) in row.iter_mut().zip(&alpha) {
                    let y = *x;
                    *x = if y < 0.0 { y * a } else { y };
                }
            }
        } else {
            // Channels first (NCHW): one slope per plane.
            for (k, plane) in v.chunks_mut(inner).enumerate() {
                let a = alpha[k % c];
                for x in plane {
                    let y = *x;
                    *x = if y < 0.0 { y * a } else { y };
                }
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
        let x = args_1!(inputs);
        let mut t = x.into_tensor();
        let shape = t.shape().to_vec();
        {
            let mut view = t.to_plain_array_view_mut::<f32>()?;
            let v = view
                .as_slice_mut()
                .context("ChannelPrelu: input is not contiguous")?;
            self.apply(v, &shape);
        }
        Ok(tvec!(t.into_tvalue()))
    }
}

impl TypedOp for ChannelPrelu {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        ensure!(inputs[0].datum_type == f32::datum_type());
        Ok(tvec!(inputs[0].without_value()))
    }
    as_op!();
}

/// The ONNX `PRelu` expansion that wires [`ChannelPrelu`] when it can.
#[derive(Debug, Clone, Hash, PartialEq, Eq)]
struct PreluExpansion;

impl Expansion for PreluExpansion {
    fn name(&self) -> StaticName {
        "Prelu".into()
    }

    fn rules<'r, 'p: 'r, 's: 'r>(
        &'s self,
        s: &mut Solver<'r>,
        inputs: &'p [TensorProxy],
        outputs: &'p [TensorProxy],
    ) -> InferenceResult {
        check_input_arity(inputs, 2)?;
        check_output_arity(outputs, 1)?;
        s.equals(&inputs[0].datum_type, &outputs[0].datum_type)?;
        s.equals(&inputs[0].shape, &outputs[0].shape)?;
        Ok(())
    }

    fn wire(
        &self,
        name: &str,
        model: &mut TypedModel,
        inputs: &[OutletId],
    ) -> TractResult<TVec<OutletId>> {
        let (a, b) = (inputs[0], inputs[1]);
        let fa = model.outlet_fact(a)?.clone();
        let fb = model.outlet_fact(b)?.clone();
        if let (Some(op), true) = (channel_op(&fa, &fb), fa.datum_type == f32::datum_type()) {
            return model.wire_node(name, op, &[a]);
        }
        // tract-onnx's own expansion.
        let rank = fa.rank();
        let mut b = b;
        while model.outlet_fact(b)?.rank() < rank {
            b = model.wire_node(
                format!("{}.add-axis-{}", name, model.outlet_fact(b)?.rank()),
                AxisOp::Add(0),
                &[b],
            )?[0];
        }
        let zero = tensor0(0.0)
            .cast_to_dt(fa.datum_type)?
            .into_owned()
            .broadcast_into_rank(rank)?;
        let ab = model.wire_node(
            format!("{name}.mul"),
            tract_onnx::tract_hir::ops::math::mul(),
            &[a, b],
        )?[0];
        let zero = model.add_const(name.to_string() + ".zero", zero)?;
        let test = model.wire_node(
            name.to_string() + ".test",
            tract_onnx::tract_core::ops::binary::TypedBinOp(
                tract_onnx::tract_core::ops::logic::comp_gt(),
                None,
            ),
            &[zero, a],
        )?;
        model.wire_node(
            name.to_string() + ".iff",
            tract_onnx::tract_core::ops::logic::Iff,
            &[test[0], ab, a],
        )
    }
}

/// The single-pass op when the slope is a constant varying along at most one axis of `x`.
fn channel_op(x: &TypedFact, alpha: &TypedFact) -> Option<ChannelPrelu> {
    let k = alpha.konst.as_ref()?;
    let xs: Vec<usize> = x.shape.as_concrete()?.to_vec();
    let mut ashape = k.shape().to_vec();
    if ashape.len() > xs.len() {
        return None;
    }
    while ashape.len() < xs.len() {
        ashape.insert(0, 1);
    }
    let axes: Vec<usize> = (0..xs.len()).filter(|&i| ashape[i] != 1).collect();
    let values: Vec<f32> = k
        .cast_to::<f32>()
        .ok()?
        .to_plain_array_view::<f32>()
        .ok()?
        .iter()
        .copied()
        .collect();
    match axes.as_slice() {
        [] => Some(ChannelPrelu {
            axis: xs.len().saturating_sub(1),
            alpha: vec![values[0].to_bits(); *xs.last()?],
        }),
        [ax] if ashape[*ax] == xs[*ax] => Some(ChannelPrelu {
            axis: *ax,
            alpha: values.iter().map(|v| v.to_bits()).collect(),
        }),
        _ => None,
    }
}

/// tract's ONNX loader with [`ChannelPrelu`] in place of the `PRelu` expansion.
pub fn onnx() -> tract_onnx::Onnx {
    let mut o = tract_onnx::onnx();
    o.op_register
        .insert("PRelu", |_, _| Ok((expand(PreluExpansion), vec![])));
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_values_are_scaled_per_channel() {
        let op = ChannelPrelu {
            axis: 1,
            alpha: [0.5f32, 2.0].iter().map(|v| v.to_bits()).collect(),
        };
        // [1, 2, 1, 2]: channel 0 then channel 1.
        let mut v = vec![-1.0, 3.0, -1.0, -4.0];
        op.apply(&mut v, &[1, 2, 1, 2]);
        assert_eq!(v, vec![-0.5, 3.0, -2.0, -8.0]);
        // Channel on the last axis.
        let op = ChannelPrelu {
            axis: 2,
            alpha: [0.5f32, 2.0].iter().map(|v| v.to_bits()).collect(),
        };
        let mut v = vec![-1.0, -1.0, 2.0, -3.0];
        op.apply(&mut v, &[1, 2, 2]);
        assert_eq!(v, vec![-0.5, -2.0, 2.0, -6.0]);
    }

    #[test]
    fn slope_axis_is_found_or_the_expansion_is_kept() {
        let x = f32::fact([1, 3, 4, 4]);
        let konst = |t: Tensor| TypedFact::try_from(t).unwrap();
        // ONNX-style slope [C, 1, 1] on NCHW: channel axis 1.
        let a = konst(tensor3(&[[[0.1f32]], [[0.2]], [[0.3]]]));
        let op = channel_op(&x, &a).unwrap();
        assert_eq!(op.axis, 1);
        assert_eq!(f32::from_bits(op.alpha[2]), 0.3);
        // NHWC slope [1, 1, C] on the last axis.
        let x = f32::fact([1, 4, 4, 3]);
        let a = konst(tensor3(&[[[0.1f32, 0.2, 0.3]]]));
        assert_eq!(channel_op(&x, &a).unwrap().axis, 3);
        // A scalar slope applies everywhere.
        let op = channel_op(&x, &konst(tensor0(0.25f32))).unwrap();
        assert_eq!(op.alpha.len(), 3);
        // A slope varying along two axes, or not constant: the stock expansion.
        let a = konst(Tensor::zero::<f32>(&[4, 1, 3]).unwrap());
        assert!(channel_op(&x, &a).is_none());
        assert!(channel_op(&x, &f32::fact([3])).is_none());
    }
}
