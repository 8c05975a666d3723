#!/usr/bin/env python3
"""Run the face networks' calls of one frame (from `workload.json` written by the Rust benchmark)
with onnxruntime on one thread, and print the median per model beside tract's, as a ratio.

The MTCNN nets are the same ONNX files tract runs. MobileFaceNet ships as TFLite, which
onnxruntime cannot read: it is converted with tflite2onnx when that works, otherwise it is run by
LiteRT (the TFLite runtime), and the table says which. Network time only: the Python side does not
do the pyramid/NMS/crops, so the ratio compares inference engines, and the Rust total is printed too.

usage: bench_face_ort.py WORKLOAD.json [--iters N]
"""
import json
import os
import statistics
import sys
import tempfile
import time

import numpy as np
import onnxruntime as ort


def session(path):
    so = ort.SessionOptions()
    so.intra_op_num_threads = 1
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(path, so, providers=["CPUExecutionProvider"])


class OrtNet:
    def __init__(self, path, label, nhwc_to_nchw=False):
        self.s = session(path)
        self.name = self.s.get_inputs()[0].name
        # tflite2onnx writes NCHW where the workload (the TFLite file's layout) is NHWC.
        self.nchw = nhwc_to_nchw
        self.label = label

    def run(self, x):
        if self.nchw:
            x = np.ascontiguousarray(x.transpose(0, 3, 1, 2))
        self.s.run(None, {self.name: x})


def free_batch(path):
    """Make the batch dimension of a converted model symbolic (the TFLite file fixes it at 2, but
    its graph does not depend on it; tract rewires it the same way), so that onnxruntime runs the
    same batch sizes as tract. Returns the new path, or the old one when that is not possible."""
    try:
        import onnx

        m = onnx.load(path)
        for v in list(m.graph.input) + list(m.graph.output):
            d = v.type.tensor_type.shape.dim
            if d:
                d[0].dim_param = "N"
        # Constant reshape targets that start with the fixed batch: let it follow the input.
        for init in m.graph.initializer:
            if init.data_type == onnx.TensorProto.INT64 and len(init.dims) == 1:
                a = onnx.numpy_helper.to_array(init)
                if a.size >= 2 and a[0] == 2:
                    a = a.copy()
                    a[0] = -1
                    init.CopyFrom(onnx.numpy_helper.from_array(a, init.name))
        del m.graph.value_info[:]
        out = path[:-5] + "_anybatch.onnx"
        onnx.save(m, out)
        return out
    except Exception as e:  # noqa: BLE001
        print(f"note: could not free the batch dimension ({e}); batches other than 2 will fail", file=sys.stderr)
        return path


class LiteRtNet:
    def __init__(self, path):
        from ai_edge_litert.interpreter import Interpreter

        self.i = Interpreter(model_path=path, num_threads=1)
        self.i.allocate_tensors()
        self.inp = self.i.get_input_details()[0]["index"]
        self.shape = None
        self.label = "LiteRT"

    def run(self, x):
        if self.shape != x.shape:
            self.i.resize_tensor_input(self.inp, list(x.shape))
            self.i.allocate_tensors()
            self.shape = x.shape
        self.i.set_tensor(self.inp, x)
        self.i.invoke()


def mobilefacenet(path):
    try:
        import tflite2onnx

        out = os.path.join(tempfile.mkdtemp(), "mobilefacenet.onnx")
        tflite2onnx.convert(path, out)
        return OrtNet(free_batch(out), "onnxruntime (tflite2onnx)", nhwc_to_nchw=True)
    except Exception as e:  # noqa: BLE001 - any conversion failure falls back
        print(f"note: tflite2onnx conversion failed ({type(e).__name__}: {e}); using LiteRT", file=sys.stderr)
        return LiteRtNet(path)


def main():
    args = sys.argv[1:]
    print(f"load average (1/5/15 min): {' '.join(open('/proc/loadavg').read().split()[:3])}")
    iters = 30
    if "--iters" in args:
        k = args.index("--iters")
        iters = int(args[k + 1])
        del args[k : k + 2]
    w = json.load(open(args[0]))
    d = w["models_dir"]
    nets = {}
    rng = np.random.default_rng(0)
    print(f"onnxruntime {ort.__version__}, 1 thread; median of {iters} runs of each frame's calls; wall ms, then thread CPU ms")
    print(f"{'detector/frame':<24} {'model':<24} {'runtime':<26} {'ort ms':>8} {'tract ms':>9} {'tract/ort':>9} {'ort cpu':>8} {'tract cpu':>9} {'ratio cpu':>9}")
    for frame, fw in w["frames"].items():
        by_model = {}
        for c in fw["calls"]:
            by_model.setdefault(c["model"], []).append(tuple(c["shape"]))
        tot_ort = tot_tract = tot_ort_cpu = tot_tract_cpu = 0.0
        for m, shapes in sorted(by_model.items()):
            if m not in nets:
                p = os.path.join(d, m)
                if m.endswith(".onnx"):
                    nets[m] = OrtNet(p, "onnxruntime")
                elif m.endswith(".tflite"):
                    nets[m] = mobilefacenet(p)
                else:
                    print(f"{frame:<24} {m:<24} (no Python runtime for this format; skipped)")
                    continue
            net = nets[m]
            xs = [rng.standard_normal(s).astype(np.float32) for s in shapes]
            for x in xs:  # warm-up
                net.run(x)
            times, cpu = [], []
            for _ in range(iters):
                t, c = time.perf_counter(), time.thread_time()
                for x in xs:
                    net.run(x)
                times.append((time.perf_counter() - t) * 1e3)
                cpu.append((time.thread_time() - c) * 1e3)
            o, oc = statistics.median(times), statistics.median(cpu)
            tr = fw["tract_ms_per_model"].get(m, float("nan"))
            trc = fw.get("tract_cpu_ms_per_model", {}).get(m, float("nan"))
            tot_ort += o
            tot_tract += tr
            tot_ort_cpu += oc
            tot_tract_cpu += trc
            print(
                f"{frame:<24} {m:<24} {net.label:<26} {o:>8.2f} {tr:>9.2f} {tr / o:>9.2f}"
                f" {oc:>8.2f} {trc:>9.2f} {trc / oc:>9.2f}"
            )
        print(
            f"{frame:<24} {'all networks':<24} {'':<26} {tot_ort:>8.2f} {tot_tract:>9.2f} {tot_tract / tot_ort:>9.2f}"
            f" {tot_ort_cpu:>8.2f} {tot_tract_cpu:>9.2f} {tot_tract_cpu / tot_ort_cpu:>9.2f}"
            f"   (tract whole frame incl. pre/post-processing: {fw['tract_total_ms']:.2f} ms wall,"
            f" {fw.get('tract_total_cpu_ms', float('nan')):.2f} ms CPU, {fw['faces']} faces)"
        )


if __name__ == "__main__":
    main()
