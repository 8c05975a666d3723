//! Neural-network inference behind a small trait, so that another runtime (for example `ort` with a
//! GPU) can be added without touching the detector or the embedders.
//!
//! The tract backend loads a model file once and keeps one optimised plan (and its run state, whose
//! buffers tract reuses) per concrete input shape: MTCNN's P-Net runs at several pyramid sizes and
//! R-/O-Net at several batch sizes, and a camera stream repeats the same few shapes every frame.

use anyhow::{anyhow, bail, Context, Result};
use std::collections::HashMap;
use std::path::Path;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::model::translator::Translate;

/// One output tensor of a network: its shape and its values in row-major order.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NetOutput {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// A loaded network with one f32 input.
pub trait Network: Send {
    /// Runs the network on `input` (row-major, `shape`) and fills `outputs` (one entry per network
    /// output, in the model's order), reusing their allocations.
    fn run(&mut self, input: &[f32], shape: &[usize], outputs: &mut Vec<NetOutput>) -> Result<()>;
}

/// Loads networks from files. The only implementation here is [`TractBackend`].
pub trait InferenceBackend {
    fn load(&self, path: &Path) -> Result<Box<dyn Network>>;
}

/// Pure-Rust CPU inference with tract: ONNX (`.onnx`), TFLite (`.tflite`) and frozen TensorFlow
/// graphs (`.pb`).
#[derive(Debug, Clone, Copy, Default)]
pub struct TractBackend;

impl InferenceBackend for TractBackend {
    fn load(&self, path: &Path) -> Result<Box<dyn Network>> {
        Ok(Box::new(TractNet::load(path)?))
    }
}

enum Source {
    /// ONNX / TensorFlow: shapes are set per run from the input.
    Inference(InferenceModel),
    /// TFLite: the file fixes its input shape.
    Typed(TypedModel),
}

type Plan = Arc<TypedRunnableModel>;

/// The first op of FaceNet's final L2 normalisation (see `TractNet::load`).
const L2_NORMALIZE_SQUARE: &str = "embeddings/Square";

/// A tract model with a cache of optimised plans by input shape.
pub struct TractNet {
    name: String,
    source: Source,
    plans: HashMap<Vec<usize>, (Plan, TypedSimpleState)>,
}

impl TractNet {
    pub fn load(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        let source = match ext.as_str() {
            "onnx" => Source::Inference(
                crate::prelu::onnx()
                    .model_for_path(path)
                    .map_err(|e| anyhow!("{name}: not a loadable ONNX model: {e:?}"))?,
            ),
            "pb" => {
                let mut m = tract_tensorflow::tensorflow()
                    .model_for_path(path)
                    .map_err(|e| anyhow!("{name}: not a loadable TensorFlow graph: {e:?}"))?;
                // davidsandberg/facenet graphs end in `tf.nn.l2_normalize(name="embeddings")`,
                // whose `Square` op tract-tensorflow lacks. The embedders L2-normalise anyway, so
                // the graph is cut at the normalisation's input (the bottleneck).
                if let Ok(sq) = m.node_by_name(L2_NORMALIZE_SQUARE) {
                    let before = sq.inputs[0];
                    m.select_output_outlets(&[before])
                        .map_err(|e| anyhow!("{name}: cutting at {L2_NORMALIZE_SQUARE}: {e:?}"))?;
                }
                Source::Inference(m)
            }
            "tflite" => Source::Typed(
                tract_tflite::tflite()
                    .model_for_path(path)
                    .map_err(|e| anyhow!("{name}: not a loadable TFLite model: {e:?}"))?,
            ),
            _ => bail!("{name}: unknown model format (expected .onnx, .tflite or .pb)"),
        };
        Ok(TractNet {
            name,
            source,
            plans: HashMap::new(),
        })
    }

    /// The fixed input shape of a TFLite model (None for shape-polymorphic formats).
    pub fn fixed_input_shape(&self) -> Option<Vec<usize>> {
        match &self.source {
            Source::Typed(m) => {
                let f = m.input_fact(0).ok()?;
                f.shape.as_concrete().map(|s| s.to_vec())
            }
            Source::Inference(_) => None,
        }
    }

    fn plan(&mut self, shape: &[usize]) -> Result<&mut (Plan, TypedSimpleState)> {
        if !self.plans.contains_key(shape) {
            let typed = match &self.source {
                Source::Inference(m) => m
                    .clone()
                    .with_input_fact(0, f32::fact(shape).into())
                    .and_then(|m| m.into_typed())
                    .map_err(|e| anyhow!("{}: input shape {shape:?}: {e:?}", self.name))?,
                Source::Typed(m) => {
                    let want = m.input_fact(0).map_err(|e| anyhow!("{e:?}"))?;
                    let fixed = want.shape.as_concrete().map(|s| s.to_vec());
                    match fixed {
                        Some(f) if f == shape => m.clone(),
                        // Same sample shape, another batch size: rewire the graph with the new
                        // batch (MobileFaceNet's file is fixed at 2; one face then costs one slot).
                        Some(f) if f.len() == shape.len() && f[1..] == shape[1..] => {
                            rebatch(m, shape[0]).map_err(|e| {
                                anyhow!("{}: cannot run with batch {}: {e:?}", self.name, shape[0])
                            })?
                        }
                        _ => bail!(
                            "{}: model input shape is {:?}, got {shape:?}",
                            self.name,
                            want.shape
                        ),
                    }
                }
            };
            // Our rewrites on the decluttered graph (where they match): TensorFlow-style
            // decomposed PReLU in one pass, depthwise convolutions vectorised, nearest-neighbour
            // resizes as a gather.
            let typed = match typed.clone().into_decluttered() {
                Ok(d) => {
                    let d = crate::prelu::fuse_decomposed_prelu(&d)
                        .map(|(m, _)| m)
                        .unwrap_or(d);
                    let d = crate::depthwise::replace_depthwise(&d)
                        .map(|(m, _)| m)
                        .unwrap_or(d);
                    crate::nearest::replace_nearest_resize(&d)
                        .map(|(m, _)| m)
                        .unwrap_or(d)
                }
                Err(_) => typed,
            };
            // tract's decluttering can fail on some graphs (FaceNet's frozen TF graph trips its
            // axis-change pass on folded batch-norm biases); then only the codegen passes run.
            let optimised = match typed.clone().into_optimized() {
                Ok(m) => m,
                Err(_) => {
                    let mut m = typed;
                    m.optimize()
                        .map_err(|e| anyhow!("{}: optimising for {shape:?}: {e:?}", self.name))?;
                    m
                }
            };
            let plan = optimised
                .into_runnable()
                .map_err(|e| anyhow!("{}: planning for {shape:?}: {e:?}", self.name))?;
            let state = plan.spawn().map_err(|e| anyhow!("{e:?}"))?;
            self.plans.insert(shape.to_vec(), (plan, state));
        }
        Ok(self.plans.get_mut(shape).expect("inserted above"))
    }
}

/// Time spent in one node of an optimised plan, summed over the profiled runs.
#[derive(Debug, Clone)]
pub struct NodeTime {
    pub name: String,
    /// The op's display, e.g. `Conv` or `OptMatMul`, with its main parameters.
    pub op: String,
    pub time: std::time::Duration,
}

impl TractNet {
    /// Runs the plan for `shape` `iters` times on `input` and returns every node's total time in
    /// plan order: to find which ops dominate a network (`idtrack diagnose profile-net`).
    pub fn profile(
        &mut self,
        input: &[f32],
        shape: &[usize],
        iters: usize,
    ) -> Result<Vec<NodeTime>> {
        let (plan, state) = self.plan(shape)?;
        let model = plan.model();
        let mut times = vec![std::time::Duration::ZERO; model.nodes().len()];
        for _ in 0..iters {
            let tensor = Tensor::from_shape(shape, input).map_err(|e| anyhow!("{e:?}"))?;
            state
                .run_plan_with_eval(tvec!(tensor.into_tvalue()), |ctx, st, node, inputs| {
                    let t = std::time::Instant::now();
                    let r = tract_onnx::tract_core::plan::eval(ctx, st, node, inputs);
                    times[node.id] += t.elapsed();
                    r
                })
                .map_err(|e| anyhow!("profiling: {e:?}"))?;
        }
        Ok(plan
            .order_without_consts()
            .iter()
            .map(|&id| {
                let n = model.node(id);
                NodeTime {
                    name: n.name.clone(),
                    op: format!(
                        "{} {}",
                        n.op().name(),
                        n.op().info().unwrap_or_default().join(" ")
                    ),
                    time: times[id],
                }
            })
            .collect())
    }
}

/// What a graph rewrite wires for one node: the new outlets, or None to copy the node as it is.
pub type NodeRewrite<'a> = dyn Fn(
        &TypedModel,
        &TypedNode,
        &mut TypedModel,
        &HashMap<OutletId, OutletId>,
    ) -> TractResult<Option<TVec<OutletId>>>
    + 'a;

/// Copies `model` node by node in evaluation order, asking `rewrite` for each node first; returns
/// the new model and how many nodes `rewrite` replaced. Replaced nodes' former inputs that
/// nothing uses any more stay in the graph unused: planning leaves them out.
pub fn rewrite_nodes(
    model: &TypedModel,
    rewrite: &NodeRewrite,
) -> TractResult<(TypedModel, usize)> {
    let t = Rewriter {
        rewrite,
        count: std::sync::atomic::AtomicUsize::new(0),
    };
    let m = t.translate_model(model)?;
    Ok((m, t.count.into_inner()))
}

struct Rewriter<'a, 'b> {
    rewrite: &'b NodeRewrite<'a>,
    count: std::sync::atomic::AtomicUsize,
}

impl std::fmt::Debug for Rewriter<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Rewriter")
    }
}

impl Translate<TypedFact, Box<dyn TypedOp>, TypedFact, Box<dyn TypedOp>> for Rewriter<'_, '_> {
    fn translate_node(
        &self,
        source: &TypedModel,
        node: &TypedNode,
        target: &mut TypedModel,
        mapping: &HashMap<OutletId, OutletId>,
    ) -> TractResult<TVec<OutletId>> {
        if let Some(o) = (self.rewrite)(source, node, target, mapping)? {
            self.count
                .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            return Ok(o);
        }
        let inputs: TVec<OutletId> = node.inputs.iter().map(|i| mapping[i]).collect();
        target.wire_node(&node.name, node.op.clone(), &inputs)
    }
}

/// Replaces every node for which `convert` gives an op by that op on the node's first input
/// (for rewrites whose other inputs are constants folded into the op).
pub fn replace_ops<O: TypedOp>(
    model: &TypedModel,
    convert: impl Fn(&TypedModel, &TypedNode) -> TractResult<Option<O>>,
) -> TractResult<(TypedModel, usize)> {
    rewrite_nodes(model, &|source, node, target, mapping| {
        let Some(op) = convert(source, node)? else {
            return Ok(None);
        };
        target
            .wire_node(&node.name, op, &[mapping[&node.inputs[0]]])
            .map(Some)
    })
}

/// Optimises and runs a one-input model: the values of its first output (tests of rewrites).
#[cfg(test)]
pub(crate) fn run_typed(m: TypedModel, x: &Tensor) -> TractResult<Vec<f32>> {
    let out = m
        .into_optimized()?
        .into_runnable()?
        .run(tvec!(x.clone().into_tvalue()))?;
    Ok(out[0]
        .to_plain_array_view::<f32>()?
        .iter()
        .copied()
        .collect())
}

/// Rewires a typed model with another batch size on its input: every op is wired again so that
/// its output facts are recomputed. Works for graphs whose ops do not hard-code the batch.
fn rebatch(model: &TypedModel, batch: usize) -> TractResult<TypedModel> {
    let source = |_: &TypedModel,
                  node: &TypedNode,
                  target: &mut TypedModel,
                  _: &HashMap<OutletId, OutletId>| {
        if !node.op_is::<tract_onnx::tract_core::ops::source::TypedSource>() {
            return Ok(None);
        }
        let mut fact = node.outputs[0].fact.clone();
        fact.shape.set(0, batch.into());
        Ok(Some(tvec!(target.add_source(&node.name, fact)?)))
    };
    Ok(rewrite_nodes(model, &source)?.0)
}

impl Network for TractNet {
    fn run(&mut self, input: &[f32], shape: &[usize], outputs: &mut Vec<NetOutput>) -> Result<()> {
        let n: usize = shape.iter().product();
        if n != input.len() {
            bail!(
                "{}: input has {} values, shape {shape:?} needs {n}",
                self.name,
                input.len()
            );
        }
        let name = self.name.clone();
        let (_, state) = self.plan(shape)?;
        let tensor = Tensor::from_shape(shape, input).map_err(|e| anyhow!("{e:?}"))?;
        let out = state
            .run(tvec!(tensor.into_tvalue()))
            .map_err(|e| anyhow!("{name}: inference failed: {e:?}"))?;
        outputs.resize_with(out.len(), NetOutput::default);
        for (o, t) in outputs.iter_mut().zip(out.iter()) {
            let view = t
                .to_plain_array_view::<f32>()
                .map_err(|e| anyhow!("{name}: output is not f32: {e:?}"))
                .context("reading network output")?;
            o.shape.clear();
            o.shape.extend_from_slice(view.shape());
            o.data.clear();
            o.data.extend(view.iter().copied());
        }
        Ok(())
    }
}
