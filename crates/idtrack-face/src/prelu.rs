//! A single-pass PReLU for tract's ONNX loader.
//!
//! tract-onnx expands ONNX `PRelu` into three broadcasting ops (`x * alpha`, `x > 0`, select),
//! each a full pass over the activation through ndarray's generic `Zip`. The MTCNN nets have a
//! PReLU after every convolution, so that expansion costs a good share of their time. When the
//! slope is a constant along one axis (one slope per channel, as in every net here), this op does
//! the same in one in-place pass; otherwise the original expansion is wired.
//!
//! TensorFlow graphs (MobileFaceNet's TFLite file) spell PReLU as `max(x, 0) + c * (x - |x|)`;
//! [`fuse_decomposed_prelu`] rewrites that into the same op.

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
    /// In place. The slopes are read from their bit patterns where used (`from_bits` is free),
    /// so an evaluation allocates nothing.
    fn apply(&self, v: &mut [f32], shape: &[usize]) {
        let c = shape[self.axis];
        let inner: usize = shape[self.axis + 1..].iter().product();
        // Always a multiply by a selected factor: a select vectorises, while
        // `if y < 0 { y * a } else { y }` became a data-dependent branch (a misprediction on
        // about every other value, 10 ns an element).
        if inner <= 1 {
            // Channels last (NHWC): one row of slopes per pixel.
            for row in v.chunks_exact_mut(c) {
                for (x, &a) in row.iter_mut().zip(&self.alpha) {
                    *x *= slope(*x, f32::from_bits(a));
                }
            }
        } else {
            // Channels first (NCHW): one slope per plane.
            for (k, plane) in v.chunks_mut(inner).enumerate() {
                let a = f32::from_bits(self.alpha[k % c]);
                for x in plane {
                    *x *= slope(*x, a);
                }
            }
        }
    }
}

/// The factor of `y`: `a` below zero, else 1.
#[inline(always)]
fn slope(y: f32, a: f32) -> f32 {
    if y < 0.0 {
        a
    } else {
        1.0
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

/// Rewrites TensorFlow's decomposed PReLU, `max(x, 0) + c * (x - |x|)` (what MobileFaceNet's
/// TFLite graph holds after every convolution), into one [`ChannelPrelu`] with slope `2c`.
///
/// tract runs that decomposition as three full passes over the activation (`Abs`, then
/// `Sub+Mul`, then `Max+Add`), each writing a new tensor: about 29 % of MobileFaceNet's time.
/// Call it on a decluttered model (where the slope is one constant `[1, .., 1, C]`). Returns the
/// model and how many PReLUs were fused; anything that does not match exactly is copied as is.
pub fn fuse_decomposed_prelu(model: &TypedModel) -> TractResult<(TypedModel, usize)> {
    crate::backend::rewrite_nodes(model, &|source, node, target, mapping| {
        let Some((x, op)) = match_decomposed(source, node) else {
            return Ok(None);
        };
        target.wire_node(&node.name, op, &[mapping[&x]]).map(Some)
    })
}

/// `node` is a binary op named `op` with one constant input: the other input and the constant.
fn with_const<'a>(
    m: &'a TypedModel,
    node: &TypedNode,
    op: &str,
) -> Option<(OutletId, &'a Arc<Tensor>)> {
    if node.op.name() != op || node.inputs.len() != 2 {
        return None;
    }
    for (i, j) in [(0, 1), (1, 0)] {
        if let Some(k) = m.outlet_fact(node.inputs[j]).ok()?.konst.as_ref() {
            return Some((node.inputs[i], k));
        }
    }
    None
}

/// The node producing `o` when it is used only once (so the rewrite leaves nothing dangling).
fn single_use(m: &TypedModel, o: OutletId) -> Option<&TypedNode> {
    (m.outlet_successors(o).len() == 1 && o.slot == 0).then(|| m.node(o.node))
}

/// `x` and the slope of `max(x, 0) + c * (x - |x|)` ending at the `Add` node `add`.
fn match_decomposed(m: &TypedModel, add: &TypedNode) -> Option<(OutletId, ChannelPrelu)> {
    if add.op.name() != "Add" || add.inputs.len() != 2 {
        return None;
    }
    for (i, j) in [(0, 1), (1, 0)] {
        let Some(max) = single_use(m, add.inputs[i]) else {
            continue;
        };
        let Some((x, zero)) = with_const(m, max, "Max") else {
            continue;
        };
        let zero_ok = zero
            .cast_to::<f32>()
            .ok()
            .and_then(|z| {
                z.to_plain_array_view::<f32>()
                    .ok()
                    .map(|s| s.iter().all(|v| *v == 0.0))
            })
            .unwrap_or(false);
        if !zero_ok {
            continue;
        }
        let Some(mul) = single_use(m, add.inputs[j]) else {
            continue;
        };
        let Some((sub_out, c)) = with_const(m, mul, "Mul") else {
            continue;
        };
        let Some(sub) = single_use(m, sub_out) else {
            continue;
        };
        if sub.op.name() != "Sub" || sub.inputs.len() != 2 || sub.inputs[0] != x {
            continue;
        }
        let Some(abs) = single_use(m, sub.inputs[1]) else {
            continue;
        };
        if abs.op.name() != "Abs" || abs.inputs.as_slice() != [x] {
            continue;
        }
        let xf = m.outlet_fact(x).ok()?;
        if xf.datum_type != f32::datum_type() {
            return None;
        }
        let slope = c.cast_to::<f32>().ok()?.into_owned();
        let mut slope2 = slope.clone();
        slope2
            .to_plain_array_view_mut::<f32>()
            .ok()?
            .iter_mut()
            .for_each(|v| *v *= 2.0);
        let af = TypedFact::try_from(slope2).ok()?;
        return channel_op(xf, &af).map(|op| (x, op));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::run_typed;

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

    /// `max(x, floor) + c * (x - |x|)` (with floor 0: PReLU as tract-tflite loads
    /// MobileFaceNet's, decluttered).
    fn decomposed_model(c: &[f32], floor: f32) -> TractResult<TypedModel> {
        use tract_onnx::tract_core::ops::{binary::TypedBinOp, element_wise::ElementWiseOp, math};
        let n = c.len();
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact([1, 3, 2, n]))?;
        let floor = m.add_const("floor", tensor0(floor).broadcast_into_rank(4)?)?;
        let relu = m.wire_node("relu", TypedBinOp(Box::new(math::Max), None), &[x, floor])?[0];
        let abs = m.wire_node("abs", ElementWiseOp(Box::new(math::Abs {}), None), &[x])?[0];
        let sub = m.wire_node("sub", TypedBinOp(Box::new(math::Sub), None), &[x, abs])?[0];
        let c = m.add_const("c", tensor1(c).into_shape(&[1, 1, 1, n])?)?;
        let mul = m.wire_node("mul", TypedBinOp(Box::new(math::Mul), None), &[sub, c])?[0];
        let add = m.wire_node("add", TypedBinOp(Box::new(math::Add), None), &[relu, mul])?;
        m.select_output_outlets(&add)?;
        Ok(m)
    }

    #[test]
    fn decomposed_prelu_is_fused_with_the_same_result() -> TractResult<()> {
        let c = [0.125f32, -0.5, 0.3];
        let m = decomposed_model(&c, 0.0)?;
        let (fused, n) = fuse_decomposed_prelu(&m)?;
        assert_eq!(n, 1);
        let values: Vec<f32> = (0..18).map(|i| i as f32 * 0.7 - 6.0).collect();
        let x = tensor1(&values).into_shape(&[1, 3, 2, 3])?;
        let (want, got) = (run_typed(m, &x)?, run_typed(fused, &x)?);
        for (i, (w, g)) in want.iter().zip(&got).enumerate() {
            // The slope is 2c: x < 0 gives x + c * 2x.
            let v = values[i];
            let expect = if v < 0.0 { 2.0 * c[i % 3] * v } else { v };
            assert!(
                (w - expect).abs() < 1e-5 && (g - expect).abs() < 1e-5,
                "{i}: {w} {g} {expect}"
            );
        }
        Ok(())
    }

    #[test]
    fn a_near_miss_is_not_fused() -> TractResult<()> {
        // `max(x, 0.5)` is not a ReLU: nothing may change.
        let m = decomposed_model(&[0.1, 0.2], 0.5)?;
        assert_eq!(fuse_decomposed_prelu(&m)?.1, 0);
        Ok(())
    }
}
