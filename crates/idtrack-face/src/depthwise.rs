//! A depthwise convolution for channels-last (NHWC) f32 activations, vectorised over channels.
//!
//! tract 0.23 has a hand-written channels-last depthwise kernel only for arm64 and wasm; on x86 it
//! runs a generic loop compiled for the baseline target (SSE2), and MobileFaceNet's 17 depthwise
//! layers were then about a quarter of its time. This op does the same arithmetic with the
//! channel loop in fixed-size blocks, compiled three times (AVX-512, AVX2+FMA, baseline) and
//! picked at run time, so the binary stays portable. [`replace_depthwise`] swaps it in for
//! tract's `Conv` where the layout fits and leaves every other convolution alone.

use tract_onnx::prelude::*;
use tract_onnx::tract_core::ops::cnn::Conv;
use tract_onnx::tract_core::ops::nn::DataFormat;
use tract_onnx::tract_hir::internal::*;

/// Channels per inner block: a multiple of every vector width used (4, 8 and 16 lanes).
const BLOCK: usize = 16;

/// Depthwise 2-D convolution, NHWC (or HWC, tract's form for a batch of one), stride and zero padding per axis, no dilation.
#[derive(Debug, Clone, Hash, PartialEq, Eq)]
pub struct DepthwiseNhwc {
    kh: usize,
    kw: usize,
    stride: [usize; 2],
    /// Zero rows above / columns left of the input.
    pad_before: [usize; 2],
    out_hw: [usize; 2],
    /// Kernel as `[kh * kw, C]`: one contiguous row of channel weights per tap.
    kernel: Arc<Tensor>,
    /// `[C]`.
    bias: Arc<Tensor>,
}

/// Where one output pixel reads: `(tap, offset of the input pixel in the image)` per tap inside
/// the image; taps in the padding are left out (they add zero).
type Taps = Vec<(usize, usize)>;

impl DepthwiseNhwc {
    fn taps(&self, ih: usize, iw: usize, c: usize, oy: usize, ox: usize, taps: &mut Taps) {
        taps.clear();
        for ty in 0..self.kh {
            let iy = (oy * self.stride[0] + ty) as isize - self.pad_before[0] as isize;
            if iy < 0 || iy >= ih as isize {
                continue;
            }
            for tx in 0..self.kw {
                let ix = (ox * self.stride[1] + tx) as isize - self.pad_before[1] as isize;
                if ix < 0 || ix >= iw as isize {
                    continue;
                }
                taps.push((ty * self.kw + tx, (iy as usize * iw + ix as usize) * c));
            }
        }
    }

    /// Runs on one image `x` (`[ih, iw, c]`) into `y` (`[oh, ow, c]`).
    fn run_image(
        &self,
        x: &[f32],
        ih: usize,
        iw: usize,
        c: usize,
        y: &mut [f32],
    ) -> TractResult<()> {
        let k = self.kernel.try_as_plain_ram()?.as_slice::<f32>()?;
        let b = self.bias.try_as_plain_ram()?.as_slice::<f32>()?;
        let mut taps = Taps::with_capacity(self.kh * self.kw);
        let [oh, ow] = self.out_hw;
        for oy in 0..oh {
            for ox in 0..ow {
                self.taps(ih, iw, c, oy, ox, &mut taps);
                let out = &mut y[(oy * ow + ox) * c..][..c];
                pixel(x, k, b, &taps, c, out);
            }
        }
        Ok(())
    }
}

/// One output pixel, every channel: the fastest variant this CPU has.
fn pixel(x: &[f32], k: &[f32], b: &[f32], taps: &Taps, c: usize, out: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above).
            return unsafe { pixel_avx512(x, k, b, taps, c, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA (checked just above).
            return unsafe { pixel_avx2(x, k, b, taps, c, out) };
        }
    }
    pixel_generic::<false>(x, k, b, taps, c, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn pixel_avx512(x: &[f32], k: &[f32], b: &[f32], taps: &Taps, c: usize, out: &mut [f32]) {
    pixel_generic::<true>(x, k, b, taps, c, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn pixel_avx2(x: &[f32], k: &[f32], b: &[f32], taps: &Taps, c: usize, out: &mut [f32]) {
    pixel_generic::<true>(x, k, b, taps, c, out)
}

/// `out[ch] = b[ch] + sum over taps of k[tap][ch] * x[offset + ch]`, in blocks of [`BLOCK`]
/// channels held in registers across the taps. `FMA`: fused multiply-add (only where the CPU
/// has it; elsewhere `mul_add` would be a library call).
#[inline(always)]
fn pixel_generic<const FMA: bool>(
    x: &[f32],
    k: &[f32],
    b: &[f32],
    taps: &Taps,
    c: usize,
    out: &mut [f32],
) {
    let full = c - c % BLOCK;
    for c0 in (0..full).step_by(BLOCK) {
        let mut acc: [f32; BLOCK] = b[c0..c0 + BLOCK].try_into().expect("block");
        for &(t, off) in taps {
            let kk: &[f32; BLOCK] = k[t * c + c0..][..BLOCK].try_into().expect("block");
            let xx: &[f32; BLOCK] = x[off + c0..][..BLOCK].try_into().expect("block");
            for i in 0..BLOCK {
                acc[i] = if FMA {
                    kk[i].mul_add(xx[i], acc[i])
                } else {
                    acc[i] + kk[i] * xx[i]
                };
            }
        }
        out[c0..c0 + BLOCK].copy_from_slice(&acc);
    }
    for ch in full..c {
        let mut acc = b[ch];
        for &(t, off) in taps {
            acc += k[t * c + ch] * x[off + ch];
        }
        out[ch] = acc;
    }
}

impl Op for DepthwiseNhwc {
    fn name(&self) -> StaticName {
        "DepthwiseNhwc".into()
    }
    fn info(&self) -> TractResult<Vec<String>> {
        Ok(vec![format!(
            "kernel {}x{} stride {:?} pad {:?} out {:?}",
            self.kh, self.kw, self.stride, self.pad_before, self.out_hw
        )])
    }
    op_as_typed_op!();
}

impl EvalOp for DepthwiseNhwc {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let x = args_1!(inputs);
        let (n, ih, iw, c) = match x.shape() {
            &[n, h, w, c] => (n, h, w, c),
            &[h, w, c] => (1, h, w, c),
            s => bail!("DepthwiseNhwc: input shape {s:?} is not NHWC or HWC"),
        };
        ensure!(
            c == self.bias.len(),
            "DepthwiseNhwc: {c} channels, {} weights",
            self.bias.len()
        );
        let [oh, ow] = self.out_hw;
        let mut y = if x.rank() == 4 {
            Tensor::zero::<f32>(&[n, oh, ow, c])?
        } else {
            Tensor::zero::<f32>(&[oh, ow, c])?
        };
        {
            let xs = x.try_as_plain_ram()?.as_slice::<f32>()?;
            let mut yv = y.try_as_plain_ram_mut()?;
            let ys = yv.as_slice_mut::<f32>()?;
            for (xi, yi) in xs
                .chunks_exact(ih * iw * c)
                .zip(ys.chunks_exact_mut(oh * ow * c))
            {
                self.run_image(xi, ih, iw, c, yi)?;
            }
        }
        Ok(tvec!(y.into_tvalue()))
    }
}

impl TypedOp for DepthwiseNhwc {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let s = &inputs[0].shape;
        let [oh, ow] = self.out_hw;
        match s.rank() {
            4 => Ok(tvec!(f32::fact([
                s[0].clone(),
                oh.into(),
                ow.into(),
                s[3].clone()
            ]))),
            3 => Ok(tvec!(f32::fact([oh.into(), ow.into(), s[2].clone()]))),
            r => bail!("DepthwiseNhwc: input rank {r}"),
        }
    }
    as_op!();
}

/// The op for a tract `Conv` node when it is a float depthwise convolution on concrete NHWC
/// input with constant kernel and bias and no dilation; None otherwise.
fn convert(model: &TypedModel, node: &TypedNode) -> TractResult<Option<DepthwiseNhwc>> {
    let Some(conv) = node.op_as::<Conv>() else {
        return Ok(None);
    };
    let ps = &conv.pool_spec;
    let hw_axis = match ps.data_format {
        DataFormat::NHWC => 1,
        DataFormat::HWC => 0,
        _ => return Ok(None),
    };
    if conv.q_params.is_some()
        || ps.rank() != 2
        || node.inputs.len() != 3
        || conv.group != ps.input_channels
        || ps.output_channels != ps.input_channels
        || ps.dilations().iter().any(|&d| d != 1)
    {
        return Ok(None);
    }
    let xf = model.outlet_fact(node.inputs[0])?;
    let (Some(shape), true) = (xf.shape.as_concrete(), xf.datum_type == f32::datum_type()) else {
        return Ok(None);
    };
    let (Some(kernel), Some(bias)) = (
        model.outlet_fact(node.inputs[1])?.konst.clone(),
        model.outlet_fact(node.inputs[2])?.konst.clone(),
    ) else {
        return Ok(None);
    };
    let c = ps.input_channels;
    if shape.len() != hw_axis + 3
        || shape[hw_axis + 2] != c
        || kernel.datum_type() != f32::datum_type()
    {
        return Ok(None);
    }
    let (kh, kw) = (ps.kernel_shape[0], ps.kernel_shape[1]);
    // [group, o/group, i/group, h*w] = [C, 1, 1, kh*kw], then tap-major.
    let g = conv
        .kernel_fmt
        .kernel_as_group_o_i_hw(&kernel, conv.group)?;
    if g.shape() != [c, 1, 1, kh * kw] {
        return Ok(None);
    }
    let gs = g.try_as_plain_ram()?.as_slice::<f32>()?;
    let mut k = vec![0f32; kh * kw * c];
    for ch in 0..c {
        for t in 0..kh * kw {
            k[t * c + ch] = gs[ch * kh * kw + t];
        }
    }
    let bias = bias.cast_to::<f32>()?;
    let bias = bias.try_as_plain_ram()?.as_slice::<f32>()?;
    let bias: Vec<f32> = match bias.len() {
        1 => vec![bias[0]; c],
        n if n == c => bias.to_vec(),
        _ => return Ok(None),
    };
    let pad = ps.computed_padding(&shape[hw_axis..hw_axis + 2]);
    let stride = ps.strides();
    Ok(Some(DepthwiseNhwc {
        kh,
        kw,
        stride: [stride[0], stride[1]],
        pad_before: [pad[0].pad_before, pad[1].pad_before],
        out_hw: [pad[0].convoluted, pad[1].convoluted],
        kernel: Arc::new(tensor1(&k).into_shape(&[kh * kw, c])?),
        bias: Arc::new(tensor1(&bias)),
    }))
}

/// Replaces every channels-last float depthwise `Conv` of a decluttered, concrete-shape model by
/// [`DepthwiseNhwc`]; returns the model and how many were replaced.
pub fn replace_depthwise(model: &TypedModel) -> TractResult<(TypedModel, usize)> {
    crate::backend::rewrite_nodes(model, &|source, node, target, mapping| {
        let Some(op) = convert(source, node)? else {
            return Ok(None);
        };
        target
            .wire_node(&node.name, op, &[mapping[&node.inputs[0]]])
            .map(Some)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use tract_onnx::tract_core::ops::cnn::{KernelFormat, PaddingSpec, PoolSpec};

    /// Deterministic values in [-1, 1].
    fn values(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|i| (((i + seed) * 2654435761) % 2001) as f32 / 1000.0 - 1.0)
            .collect()
    }

    /// A model with one depthwise `Conv` the way tract-tflite builds it (kernel `[1, kh, kw, C]`,
    /// OHWI, one group per channel).
    fn conv_model(
        shape: &[usize],
        k: usize,
        stride: usize,
        padding: PaddingSpec,
    ) -> TractResult<TypedModel> {
        let c = *shape.last().unwrap();
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact(shape))?;
        let kernel = tensor1(&values(k * k * c, 7)).into_shape(&[1, k, k, c])?;
        let kernel = m.add_const("k", kernel)?;
        let bias = m.add_const("b", tensor1(&values(c, 3)))?;
        let op = Conv {
            pool_spec: PoolSpec {
                data_format: if shape.len() == 4 {
                    DataFormat::NHWC
                } else {
                    DataFormat::HWC
                },
                kernel_shape: tvec![k, k],
                padding,
                dilations: None,
                strides: Some(tvec![stride, stride]),
                input_channels: c,
                output_channels: c,
            },
            kernel_fmt: KernelFormat::OHWI,
            group: c,
            q_params: None,
        };
        let y = m.wire_node("conv", op, &[x, kernel, bias])?;
        m.select_output_outlets(&y)?;
        Ok(m)
    }

    fn run(m: TypedModel, x: &Tensor) -> TractResult<Tensor> {
        let out = m
            .into_optimized()?
            .into_runnable()?
            .run(tvec!(x.clone().into_tvalue()))?;
        Ok(out[0].clone().into_tensor())
    }

    #[test]
    fn matches_tracts_depthwise_convolution() -> TractResult<()> {
        // Channels a multiple of the block and not (the scalar tail), strides 1 and 2, odd and
        // even sizes, SAME (asymmetric padding at stride 2) and VALID, batched and HWC.
        let cases: [(&[usize], usize, usize, PaddingSpec); 5] = [
            (&[2, 9, 8, 32], 3, 1, PaddingSpec::SameUpper),
            (&[1, 10, 7, 20], 3, 2, PaddingSpec::SameUpper),
            (&[12, 11, 16], 3, 2, PaddingSpec::SameUpper),
            (&[7, 7, 5], 5, 1, PaddingSpec::Valid),
            (
                &[1, 6, 6, 48],
                3,
                1,
                PaddingSpec::Explicit(tvec![1, 0], tvec![0, 1]),
            ),
        ];
        for (shape, k, stride, padding) in cases {
            let m = conv_model(shape, k, stride, padding.clone())?;
            let (replaced, n) = replace_depthwise(&m)?;
            assert_eq!(n, 1, "{shape:?} {padding:?}: not replaced");
            let x = tensor1(&values(shape.iter().product(), 11)).into_shape(shape)?;
            let want = run(m, &x)?;
            let got = run(replaced, &x)?;
            assert_eq!(want.shape(), got.shape(), "{shape:?} {padding:?}");
            let (w, g) = (
                want.to_plain_array_view::<f32>()?,
                got.to_plain_array_view::<f32>()?,
            );
            let worst = w
                .iter()
                .zip(g.iter())
                .map(|(a, b)| (a - b).abs())
                .fold(0f32, f32::max);
            assert!(
                worst < 1e-4,
                "{shape:?} {padding:?}: max difference {worst}"
            );
        }
        Ok(())
    }

    #[test]
    fn other_convolutions_are_left_to_tract() -> TractResult<()> {
        // A channels-first depthwise convolution is not ours.
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact([1, 4, 6, 6]))?;
        let kernel = m.add_const("k", tensor1(&values(36, 1)).into_shape(&[4, 1, 3, 3])?)?;
        let bias = m.add_const("b", tensor1(&[0f32; 4]))?;
        let op = Conv {
            pool_spec: PoolSpec {
                data_format: DataFormat::NCHW,
                kernel_shape: tvec![3, 3],
                padding: PaddingSpec::Valid,
                dilations: None,
                strides: None,
                input_channels: 4,
                output_channels: 4,
            },
            kernel_fmt: KernelFormat::OIHW,
            group: 4,
            q_params: None,
        };
        let y = m.wire_node("conv", op, &[x, kernel, bias])?;
        m.select_output_outlets(&y)?;
        assert_eq!(replace_depthwise(&m)?.1, 0);
        Ok(())
    }
}
