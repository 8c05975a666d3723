//! A depthwise convolution for f32 activations, vectorised, channels last or first.
//!
//! tract 0.23 has a hand-written channels-last depthwise kernel only for arm64 and wasm; on x86 it
//! runs a generic loop compiled for the baseline target (SSE2), and MobileFaceNet's 17 depthwise
//! layers were then about a quarter of its time (RetinaFace's channels-first ones a fifth of
//! its). This op does the same arithmetic with its inner loops compiled three times (AVX-512,
//! AVX2+FMA, baseline) and picked at run time, so the binary stays portable:
//! - channels last (NHWC, MobileFaceNet): per output pixel, blocks of 16 channels held in
//!   registers across the taps;
//! - channels first (NCHW, RetinaFace): per channel plane, the input padded once (and split
//!   into one plane per column phase when the stride is 2), then every output row is a sum of
//!   contiguous rows scaled by one weight each.
//!
//! [`replace_depthwise`] swaps it in for tract's `Conv` where the layout fits and leaves every
//! other convolution alone.

use tract_onnx::prelude::*;
use tract_onnx::tract_core::ops::cnn::Conv;
use tract_onnx::tract_core::ops::nn::DataFormat;
use tract_onnx::tract_hir::internal::*;

/// Channels per inner block (channels last): a multiple of every vector width used (4, 8, 16).
const BLOCK: usize = 16;

/// Depthwise 2-D convolution with stride and zero padding per axis, no dilation. Input NHWC or
/// NCHW, or HWC / CHW (tract's form for a batch of one).
#[derive(Debug, Clone, Hash, PartialEq, Eq)]
pub struct Depthwise {
    channels_last: bool,
    kh: usize,
    kw: usize,
    stride: [usize; 2],
    /// Zero rows above / columns left of the input.
    pad_before: [usize; 2],
    out_hw: [usize; 2],
    /// Channels last: `[kh * kw, C]`, one contiguous row of channel weights per tap. Channels
    /// first: `[C, kh * kw]`.
    kernel: Arc<Tensor>,
    /// `[C]`.
    bias: Arc<Tensor>,
}

/// Where one output pixel reads (channels last): `(tap, offset of the input pixel in the
/// image)` per tap inside the image; taps in the padding are left out (they add zero).
type Taps = Vec<(usize, usize)>;

/// Channels last, one output pixel: `(input image, kernel, bias, taps, channels, out)`.
type PixelFn = fn(&[f32], &[f32], &[f32], &Taps, usize, &mut [f32]);
/// Channels first, one output row: `(out, bias, padded input, (start, weight) per tap)`.
type RowFn = fn(&mut [f32], f32, &[f32], &[(usize, f32)]);

/// The vectorised inner loops, one set per instruction set.
#[derive(Clone, Copy)]
struct Kernels {
    pixel: PixelFn,
    row: RowFn,
}

impl Kernels {
    /// The fastest set this CPU has.
    fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Kernels {
                    // SAFETY (both): the CPU has AVX-512F and FMA (checked just above).
                    pixel: |x, k, b, t, c, o| unsafe { x86::pixel_avx512(x, k, b, t, c, o) },
                    row: |o, b, x, s| unsafe { x86::row_avx512(o, b, x, s) },
                };
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Kernels {
                    // SAFETY (both): the CPU has AVX2 and FMA (checked just above).
                    pixel: |x, k, b, t, c, o| unsafe { x86::pixel_avx2(x, k, b, t, c, o) },
                    row: |o, b, x, s| unsafe { x86::row_avx2(o, b, x, s) },
                };
            }
        }
        Kernels {
            pixel: pixel_generic::<false>,
            row: row_generic::<false>,
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::*;

    #[target_feature(enable = "avx512f,fma")]
    pub fn pixel_avx512(x: &[f32], k: &[f32], b: &[f32], t: &Taps, c: usize, o: &mut [f32]) {
        pixel_generic::<true>(x, k, b, t, c, o)
    }
    #[target_feature(enable = "avx2,fma")]
    pub fn pixel_avx2(x: &[f32], k: &[f32], b: &[f32], t: &Taps, c: usize, o: &mut [f32]) {
        pixel_generic::<true>(x, k, b, t, c, o)
    }
    #[target_feature(enable = "avx512f,fma")]
    pub fn row_avx512(out: &mut [f32], bias: f32, x: &[f32], srcs: &[(usize, f32)]) {
        row_generic::<true>(out, bias, x, srcs)
    }
    #[target_feature(enable = "avx2,fma")]
    pub fn row_avx2(out: &mut [f32], bias: f32, x: &[f32], srcs: &[(usize, f32)]) {
        row_generic::<true>(out, bias, x, srcs)
    }
}

/// `acc + k * x`, fused where the CPU has FMA (elsewhere `mul_add` would be a library call).
#[inline(always)]
fn madd<const FMA: bool>(acc: f32, k: f32, x: f32) -> f32 {
    if FMA {
        k.mul_add(x, acc)
    } else {
        acc + k * x
    }
}

/// Channels last, one output pixel: `out[ch] = b[ch] + sum over taps of k[tap][ch] *
/// x[offset + ch]`, in blocks of [`BLOCK`] channels held in registers across the taps.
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
                acc[i] = madd::<FMA>(acc[i], kk[i], xx[i]);
            }
        }
        out[c0..c0 + BLOCK].copy_from_slice(&acc);
    }
    for ch in full..c {
        let mut acc = b[ch];
        for &(t, off) in taps {
            acc = madd::<FMA>(acc, k[t * c + ch], x[off + ch]);
        }
        out[ch] = acc;
    }
}

/// Channels first, one output row: `out = bias + sum of w * x[start..]` over `(start, w)`.
#[inline(always)]
fn row_generic<const FMA: bool>(out: &mut [f32], bias: f32, x: &[f32], srcs: &[(usize, f32)]) {
    let n = out.len();
    out.fill(bias);
    for &(start, w) in srcs {
        for (o, &v) in out.iter_mut().zip(&x[start..start + n]) {
            *o = madd::<FMA>(*o, w, v);
        }
    }
}

impl Depthwise {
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

    /// One image `x` (`[ih, iw, c]` or `[c, ih, iw]`) into `y` (the same layout).
    fn run_image(
        &self,
        ks: Kernels,
        x: &[f32],
        image: [usize; 3],
        y: &mut [f32],
    ) -> TractResult<()> {
        let k = self.kernel.try_as_plain_ram()?.as_slice::<f32>()?;
        let b = self.bias.try_as_plain_ram()?.as_slice::<f32>()?;
        if self.channels_last {
            self.run_hwc(ks.pixel, k, b, x, image, y);
        } else {
            self.run_chw(ks.row, k, b, x, image, y);
        }
        Ok(())
    }

    /// Channels last: `[ih, iw, c]` into `[oh, ow, c]`.
    fn run_hwc(
        &self,
        pixel: PixelFn,
        k: &[f32],
        b: &[f32],
        x: &[f32],
        [ih, iw, c]: [usize; 3],
        y: &mut [f32],
    ) {
        let mut taps = Taps::with_capacity(self.kh * self.kw);
        let [oh, ow] = self.out_hw;
        for oy in 0..oh {
            for ox in 0..ow {
                self.taps(ih, iw, c, oy, ox, &mut taps);
                let out = &mut y[(oy * ow + ox) * c..][..c];
                pixel(x, k, b, &taps, c, out);
            }
        }
    }

    /// Channels first: `[c, ih, iw]` into `[c, oh, ow]`.
    fn run_chw(
        &self,
        row: RowFn,
        k: &[f32],
        b: &[f32],
        x: &[f32],
        [c, ih, iw]: [usize; 3],
        y: &mut [f32],
    ) {
        let [oh, ow] = self.out_hw;
        let [sh, sw] = self.stride;
        let [pt, pl] = self.pad_before;
        // The padded plane: every row and column any output reads.
        let (ph, pw) = ((oh - 1) * sh + self.kh, (ow - 1) * sw + self.kw);
        // Column phase q holds padded columns q, q + sw, q + 2 sw, ...: tap tx then reads
        // phase tx % sw from column ox + tx / sw, contiguously.
        let qw = pw.div_ceil(sw);
        let mut phases = vec![0f32; sw * ph * qw];
        let mut srcs: Vec<(usize, f32)> = Vec::with_capacity(self.kh * self.kw);
        for ch in 0..c {
            let plane = &x[ch * ih * iw..][..ih * iw];
            phases.fill(0.0);
            // Input column ix is padded column ix + pl; those past the last one read are
            // dropped.
            let n = iw.min(pw.saturating_sub(pl));
            for py in pt..(pt + ih).min(ph) {
                let src = &plane[(py - pt) * iw..][..n];
                if sw == 1 {
                    phases[py * qw + pl..][..n].copy_from_slice(src);
                    continue;
                }
                for q in 0..sw {
                    // The first input column of phase q, and where it goes.
                    let ix0 = (q + sw - pl % sw) % sw;
                    if ix0 >= n {
                        continue;
                    }
                    let dst = &mut phases[(q * ph + py) * qw + (ix0 + pl) / sw..];
                    for (d, &v) in dst.iter_mut().zip(src[ix0..].iter().step_by(sw)) {
                        *d = v;
                    }
                }
            }
            let kc = &k[ch * self.kh * self.kw..][..self.kh * self.kw];
            let out = &mut y[ch * oh * ow..][..oh * ow];
            for (oy, orow) in out.chunks_exact_mut(ow).enumerate() {
                srcs.clear();
                for ty in 0..self.kh {
                    let py = oy * sh + ty;
                    for tx in 0..self.kw {
                        let start = ((tx % sw) * ph + py) * qw + tx / sw;
                        srcs.push((start, kc[ty * self.kw + tx]));
                    }
                }
                row(orow, b[ch], &phases, &srcs);
            }
        }
    }
}

impl Op for Depthwise {
    fn name(&self) -> StaticName {
        "Depthwise".into()
    }
    fn info(&self) -> TractResult<Vec<String>> {
        Ok(vec![format!(
            "{} kernel {}x{} stride {:?} pad {:?} out {:?}",
            if self.channels_last {
                "channels last"
            } else {
                "channels first"
            },
            self.kh,
            self.kw,
            self.stride,
            self.pad_before,
            self.out_hw
        )])
    }
    op_as_typed_op!();
}

impl EvalOp for Depthwise {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let x = args_1!(inputs);
        let shape = x.shape().to_vec();
        let (n, image): (usize, [usize; 3]) = match shape.as_slice() {
            &[n, a, b, c] => (n, [a, b, c]),
            &[a, b, c] => (1, [a, b, c]),
            s => bail!("Depthwise: input shape {s:?} is not of rank 3 or 4"),
        };
        let c = if self.channels_last {
            image[2]
        } else {
            image[0]
        };
        ensure!(
            c == self.bias.len(),
            "Depthwise: {c} channels, {} weights",
            self.bias.len()
        );
        let [oh, ow] = self.out_hw;
        let mut oshape: TVec<usize> = if self.channels_last {
            tvec![oh, ow, c]
        } else {
            tvec![c, oh, ow]
        };
        if shape.len() == 4 {
            oshape.insert(0, n);
        }
        let mut y = Tensor::zero::<f32>(&oshape)?;
        let ks = Kernels::detect();
        {
            let xs = x.try_as_plain_ram()?.as_slice::<f32>()?;
            let mut yv = y.try_as_plain_ram_mut()?;
            let ys = yv.as_slice_mut::<f32>()?;
            let per_out = oh * ow * c;
            for (xi, yi) in xs
                .chunks_exact(image.iter().product())
                .zip(ys.chunks_exact_mut(per_out))
            {
                self.run_image(ks, xi, image, yi)?;
            }
        }
        Ok(tvec!(y.into_tvalue()))
    }
}

impl TypedOp for Depthwise {
    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let s = &inputs[0].shape;
        let r = s.rank();
        ensure!(r == 3 || r == 4, "Depthwise: input rank {r}");
        let [oh, ow] = self.out_hw;
        let mut dims: TVec<TDim> = s.iter().cloned().collect();
        // The spatial axes: right after the batch (channels last) or after the channels.
        let h = r - 3 + usize::from(!self.channels_last);
        dims[h] = oh.into();
        dims[h + 1] = ow.into();
        Ok(tvec!(f32::fact(dims)))
    }
    as_op!();
}

/// The op for a tract `Conv` node when it is a float depthwise convolution on concrete input
/// (NHWC, HWC, NCHW or CHW) with constant kernel and bias and no dilation; None otherwise.
fn convert(model: &TypedModel, node: &TypedNode) -> TractResult<Option<Depthwise>> {
    let Some(conv) = node.op_as::<Conv>() else {
        return Ok(None);
    };
    let ps = &conv.pool_spec;
    // (channels last, first spatial axis, channel axis)
    let (channels_last, hw_axis, c_axis) = match ps.data_format {
        DataFormat::NHWC => (true, 1, 3),
        DataFormat::HWC => (true, 0, 2),
        DataFormat::NCHW => (false, 2, 1),
        DataFormat::CHW => (false, 1, 0),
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
    let rank = if matches!(ps.data_format, DataFormat::NHWC | DataFormat::NCHW) {
        4
    } else {
        3
    };
    if shape.len() != rank || shape[c_axis] != c || kernel.datum_type() != f32::datum_type() {
        return Ok(None);
    }
    let (kh, kw) = (ps.kernel_shape[0], ps.kernel_shape[1]);
    // [group, o/group, i/group, h*w] = [C, 1, 1, kh*kw].
    let g = conv
        .kernel_fmt
        .kernel_as_group_o_i_hw(&kernel, conv.group)?;
    if g.shape() != [c, 1, 1, kh * kw] {
        return Ok(None);
    }
    let gs = g.try_as_plain_ram()?.as_slice::<f32>()?;
    let kernel = if channels_last {
        let mut k = vec![0f32; kh * kw * c];
        for ch in 0..c {
            for t in 0..kh * kw {
                k[t * c + ch] = gs[ch * kh * kw + t];
            }
        }
        tensor1(&k).into_shape(&[kh * kw, c])?
    } else {
        tensor1(gs).into_shape(&[c, kh * kw])?
    };
    let bias = bias.cast_to::<f32>()?;
    let bias = bias.try_as_plain_ram()?.as_slice::<f32>()?;
    let bias: Vec<f32> = match bias.len() {
        1 => vec![bias[0]; c],
        n if n == c => bias.to_vec(),
        _ => return Ok(None),
    };
    let pad = ps.computed_padding(&shape[hw_axis..hw_axis + 2]);
    let stride = ps.strides();
    let out_hw = [pad[0].convoluted, pad[1].convoluted];
    if out_hw.contains(&0) {
        return Ok(None);
    }
    Ok(Some(Depthwise {
        channels_last,
        kh,
        kw,
        stride: [stride[0], stride[1]],
        pad_before: [pad[0].pad_before, pad[1].pad_before],
        out_hw,
        kernel: Arc::new(kernel),
        bias: Arc::new(tensor1(&bias)),
    }))
}

/// Replaces every float depthwise `Conv` of a decluttered, concrete-shape model by
/// [`Depthwise`]; returns the model and how many were replaced.
pub fn replace_depthwise(model: &TypedModel) -> TractResult<(TypedModel, usize)> {
    crate::backend::replace_ops(model, convert)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::run_typed;
    use tract_onnx::tract_core::ops::cnn::{KernelFormat, PaddingSpec, PoolSpec};

    /// Deterministic values in [-1, 1].
    fn values(n: usize, seed: usize) -> Vec<f32> {
        (0..n)
            .map(|i| (((i + seed) * 2654435761) % 2001) as f32 / 1000.0 - 1.0)
            .collect()
    }

    /// A model with one depthwise `Conv` the way tract's loaders build them: channels last as
    /// tract-tflite (kernel `[1, kh, kw, C]`, OHWI), channels first as tract-onnx (kernel
    /// `[C, 1, kh, kw]`, OIHW); one group per channel.
    fn conv_model(
        fmt: DataFormat,
        shape: &[usize],
        k: usize,
        stride: usize,
        padding: PaddingSpec,
        group: usize,
    ) -> TractResult<TypedModel> {
        let c = shape[fmt.shape(shape)?.c_axis()];
        let mut m = TypedModel::default();
        let x = m.add_source("x", f32::fact(shape))?;
        let per = c / group;
        let (kernel, kernel_fmt) = if fmt.c_is_last() {
            let kernel = tensor1(&values(k * k * c * per, 7)).into_shape(&[per, k, k, c])?;
            (kernel, KernelFormat::OHWI)
        } else {
            let kernel = tensor1(&values(k * k * c * per, 7)).into_shape(&[c, per, k, k])?;
            (kernel, KernelFormat::OIHW)
        };
        let kernel = m.add_const("k", kernel)?;
        let bias = m.add_const("b", tensor1(&values(c, 3)))?;
        let op = Conv {
            pool_spec: PoolSpec {
                data_format: fmt,
                kernel_shape: tvec![k, k],
                padding,
                dilations: None,
                strides: Some(tvec![stride, stride]),
                input_channels: c,
                output_channels: c,
            },
            kernel_fmt,
            group,
            q_params: None,
        };
        let y = m.wire_node("conv", op, &[x, kernel, bias])?;
        m.select_output_outlets(&y)?;
        Ok(m)
    }

    #[test]
    fn matches_tracts_depthwise_convolution() -> TractResult<()> {
        use DataFormat::*;
        // Both layouts, batched and not; channels a multiple of the block and not (the scalar
        // tail); strides 1 and 2 with odd and even sizes; SAME (asymmetric at stride 2), VALID
        // (with columns left over) and explicit padding; 3x3 and 5x5 kernels.
        let cases: [(DataFormat, &[usize], usize, usize, PaddingSpec); 10] = [
            (NHWC, &[2, 9, 8, 32], 3, 1, PaddingSpec::SameUpper),
            (NHWC, &[1, 10, 7, 20], 3, 2, PaddingSpec::SameUpper),
            (HWC, &[12, 11, 16], 3, 2, PaddingSpec::SameUpper),
            (HWC, &[7, 7, 5], 5, 1, PaddingSpec::Valid),
            (
                NHWC,
                &[1, 6, 6, 48],
                3,
                1,
                PaddingSpec::Explicit(tvec![1, 0], tvec![0, 1]),
            ),
            (
                NCHW,
                &[2, 4, 9, 8],
                3,
                1,
                PaddingSpec::Explicit(tvec![1, 1], tvec![1, 1]),
            ),
            (
                NCHW,
                &[1, 3, 10, 7],
                3,
                2,
                PaddingSpec::Explicit(tvec![1, 1], tvec![1, 1]),
            ),
            (CHW, &[5, 11, 12], 3, 2, PaddingSpec::SameUpper),
            (CHW, &[2, 8, 9], 5, 2, PaddingSpec::Valid),
            (
                NCHW,
                &[1, 2, 6, 6],
                3,
                1,
                PaddingSpec::Explicit(tvec![0, 2], tvec![1, 0]),
            ),
        ];
        for (fmt, shape, k, stride, padding) in cases {
            let what = format!("{fmt:?} {shape:?} k{k} s{stride} {padding:?}");
            let c = shape[fmt.shape(shape)?.c_axis()];
            let m = conv_model(fmt, shape, k, stride, padding, c)?;
            let (replaced, n) = replace_depthwise(&m)?;
            assert_eq!(n, 1, "{what}: not replaced");
            let x = tensor1(&values(shape.iter().product(), 11)).into_shape(shape)?;
            let (w, g) = (run_typed(m, &x)?, run_typed(replaced, &x)?);
            assert_eq!(w.len(), g.len(), "{what}");
            let worst = w
                .iter()
                .zip(&g)
                .map(|(a, b)| (a - b).abs())
                .fold(0f32, f32::max);
            assert!(worst < 1e-4, "{what}: max difference {worst}");
        }
        Ok(())
    }

    #[test]
    fn other_convolutions_are_left_to_tract() -> TractResult<()> {
        // Two channels per group is not depthwise.
        let m = conv_model(DataFormat::NCHW, &[1, 4, 6, 6], 3, 1, PaddingSpec::Valid, 2)?;
        assert_eq!(replace_depthwise(&m)?.1, 0);
        let m = conv_model(DataFormat::NHWC, &[1, 6, 6, 4], 3, 1, PaddingSpec::Valid, 1)?;
        assert_eq!(replace_depthwise(&m)?.1, 0);
        Ok(())
    }
}
