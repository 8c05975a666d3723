//! Nearest-neighbour `Resize` as one precomputed gather.
//!
//! RetinaFace's feature pyramid upsamples twice with ONNX `Resize` (nearest). tract evaluates it
//! axis by axis through a general interpolation loop (a zero fill, then a weighted sum over a
//! window per output value), about 8 % of the detector's time. With every shape concrete, each
//! output value is a copy of one input value, so the rewrite asks tract's own op which one (by
//! running it once on a tensor of element indices) and replaces it by a table lookup: the same
//! values by construction.

use tract_onnx::prelude::*;
use tract_onnx::tract_core::ops::nn::{Interpolator, Resize};
use tract_onnx::tract_hir::internal::*;

/// `y[i] = x[index[i]]`, `y` of shape `out_shape`.
#[derive(Debug, Clone, Hash, PartialEq, Eq)]
pub struct GatherResize {
    index: Arc<Vec<u32>>,
    in_len: usize,
    out_shape: TVec<usize>,
}

impl Op for GatherResize {
    fn name(&self) -> StaticName {
        "GatherResize".into()
    }
    fn info(&self) -> TractResult<Vec<String>> {
        Ok(vec![format!("to {:?}", self.out_shape)])
    }
    op_as_typed_op!();
}

impl EvalOp for GatherResize {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let x = &inputs[0];
        ensure!(
            x.len() == self.in_len,
            "GatherResize: input of {} values, planned for {}",
            x.len(),
            self.in_len
        );
        let xs = x.try_as_plain_ram()?.as_slice::<f32>()?;
        let y: Vec<f32> = self.index.iter().map(|&i| xs[i as usize]).collect();
        Ok(tvec!(tensor1(&y)
            .into_shape(&self.out_shape)?
            .into_tvalue()))
    }
}

impl TypedOp for GatherResize {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        ensure!(inputs[0].datum_type == f32::datum_type());
        Ok(tvec!(f32::fact(&*self.out_shape)))
    }
    as_op!();
}

/// The gather for a nearest-neighbour `Resize` node on a concrete f32 input whose other inputs
/// are constants; None otherwise.
fn convert(model: &TypedModel, node: &TypedNode) -> TractResult<Option<GatherResize>> {
    let Some(resize) = node.op_as::<Resize>() else {
        return Ok(None);
    };
    if resize.interpolator != Interpolator::Nearest {
        return Ok(None);
    }
    let xf = model.outlet_fact(node.inputs[0])?;
    let Some(shape) = xf.shape.as_concrete() else {
        return Ok(None);
    };
    let n: usize = shape.iter().product();
    // Indices must be exact in f32.
    if xf.datum_type != f32::datum_type() || n == 0 || n >= 1 << 24 {
        return Ok(None);
    }
    let mut inputs: TVec<TValue> = tvec![];
    let ramp: Vec<f32> = (0..n).map(|i| i as f32).collect();
    inputs.push(tensor1(&ramp).into_shape(shape)?.into_tvalue());
    for i in &node.inputs[1..] {
        let Some(k) = model.outlet_fact(*i)?.konst.clone() else {
            return Ok(None);
        };
        inputs.push(k.into_tvalue());
    }
    let Some(out) = node.op.eval_out_of_plan(inputs)? else {
        return Ok(None);
    };
    let y = &out[0];
    let mut index = Vec::with_capacity(y.len());
    for &v in y.try_as_plain_ram()?.as_slice::<f32>()? {
        // A value that is not an input index means the op mixed values: not a pure copy.
        if v < 0.0 || v >= n as f32 || v.fract() != 0.0 {
            return Ok(None);
        }
        index.push(v as u32);
    }
    Ok(Some(GatherResize {
        index: Arc::new(index),
        in_len: n,
        out_shape: y.shape().into(),
    }))
}

/// Replaces every nearest-neighbour `Resize` of a concrete-shape model by [`GatherResize`];
/// returns the model and how many were replaced.
pub fn replace_nearest_resize(model: &TypedModel) -> TractResult<(TypedModel, usize)> {
    crate::backend::replace_ops(model, convert)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::run_typed;
    use tract_onnx::tract_core::ops::nn::{CoordTransformer, Nearest};

    fn resize_model(
        shape: &[usize],
        scales: &[f32],
        interpolator: Interpolator,
        coord: CoordTransformer,
    ) -> TractResult<TypedModel> {
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact(shape))?;
        let s = m.add_const("scales", tensor1(scales))?;
        let op = Resize {
            coord_transformer: coord,
            interpolator,
            nearest: Nearest::Floor,
            optional_scales_input: Some(1),
            optional_sizes_input: None,
        };
        let y = m.wire_node("resize", op, &[x, s])?;
        m.select_output_outlets(&y)?;
        Ok(m)
    }

    #[test]
    fn nearest_resizes_become_an_identical_gather() -> TractResult<()> {
        // RetinaFace's 2x upsampling, and an odd, non-integer scale with half-pixel centres.
        for (shape, scales, coord) in [
            (
                &[1, 3, 4, 5][..],
                &[1.0f32, 1.0, 2.0, 2.0][..],
                CoordTransformer::Asymmetric,
            ),
            (&[2, 3, 5], &[1.0, 1.7, 0.6], CoordTransformer::HalfPixel),
        ] {
            let m = resize_model(shape, scales, Interpolator::Nearest, coord)?;
            let (g, n) = replace_nearest_resize(&m)?;
            assert_eq!(n, 1);
            let len: usize = shape.iter().product();
            let x = tensor1(
                &(0..len)
                    .map(|i| (i * 7 % 13) as f32 - 6.5)
                    .collect::<Vec<_>>(),
            )
            .into_shape(shape)?;
            assert_eq!(run_typed(m, &x)?, run_typed(g, &x)?, "{shape:?} {scales:?}");
        }
        Ok(())
    }

    #[test]
    fn interpolating_resizes_are_left_to_tract() -> TractResult<()> {
        let m = resize_model(
            &[1, 1, 4, 4],
            &[1.0, 1.0, 2.0, 2.0],
            Interpolator::Linear,
            CoordTransformer::HalfPixel,
        )?;
        assert_eq!(replace_nearest_resize(&m)?.1, 0);
        Ok(())
    }
}
