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
    def __init__(self, path, label):
        self.s = session(path)
        self.name = self.s.get_inputs()[0].name
        shape = self.s.get_inputs()[0].shape
        # tflite2onnx writes NCHW; the workload shapes are NHWC.
        self.nchw = len(shape) == 4 and shape[1] == 3 and shape[3] != 3
        self.label = label

    def run(self, x):
        if self.nchw:
            x = np.ascontiguousarray(x.transpose(0, 3, 1, 2))
        self.s.run(None, {self.name: x})


class LiteRtNet:
    def __init__(self, path):
        from ai_edge_litert.interpreter import Interpreter

        self.i = Interpreter(model_path=path, num_threads=1)
        self.i.allocate_tensors()
        self.inp = self.i.get_input_details()[0]["index"]
        self.label = "LiteRT"

    def run(self, x):
        self.i.set_tensor(self.inp, x)
        self.i.invoke()


def mobilefacenet(path):
    try:
        import tflite2onnx

        out = os.path.join(tempfile.mkdtemp(), "mobilefacenet.onnx")
        tflite2onnx.convert(path, out)
        return OrtNet(out, "onnxruntime (tflite2onnx)")
    except Exception as e:  # noqa: BLE001 - any conversion failure falls back
        print(f"note: tflite2onnx conversion failed ({type(e).__name__}: {e}); using LiteRT", file=sys.stderr)
        return LiteRtNet(path)


def main():
    args = sys.argv[1:]
    iters = 30
    if "--iters" in args:
        k = args.index("--iters")
        iters = int(args[k + 1])
        del args[k : k + 2]
    w = json.load(open(args[0]))
    d = w["models_dir"]
    nets = {}
    rng = np.random.default_rng(0)
    print(f"onnxruntime {ort.__version__}, 1 thread; median of {iters} runs of each frame's calls")
    print(f"{'frame':<12} {'model':<24} {'runtime':<26} {'ort ms':>8} {'tract ms':>9} {'tract/ort':>9}")
    for frame, fw in w["frames"].items():
        by_model = {}
        for c in fw["calls"]:
            by_model.setdefault(c["model"], []).append(tuple(c["shape"]))
        tot_ort = 0.0
        tot_tract = 0.0
        for m, shapes in sorted(by_model.items()):
            if m not in nets:
                p = os.path.join(d, m)
                if m.endswith(".onnx"):
                    nets[m] = OrtNet(p, "onnxruntime")
                elif m.endswith(".tflite"):
                    nets[m] = mobilefacenet(p)
                else:
                    print(f"{frame:<12} {m:<24} (no Python runtime for this format; skipped)")
                    continue
            net = nets[m]
            xs = [rng.standard_normal(s).astype(np.float32) for s in shapes]
            for x in xs:  # warm-up
                net.run(x)
            times = []
            for _ in range(iters):
                t = time.perf_counter()
                for x in xs:
                    net.run(x)
                times.append((time.perf_counter() - t) * 1e3)
            o = statistics.median(times)
            tr = fw["tract_ms_per_model"].get(m, float("nan"))
            tot_ort += o
            tot_tract += tr
            print(f"{frame:<12} {m:<24} {net.label:<26} {o:>8.2f} {tr:>9.2f} {tr / o:>9.2f}")
        print(
            f"{frame:<12} {'all networks':<24} {'':<26} {tot_ort:>8.2f} {tot_tract:>9.2f} {tot_tract / tot_ort:>9.2f}"
            f"   (tract whole frame incl. pre/post-processing: {fw['tract_total_ms']:.2f} ms, {fw['faces']} faces)"
        )


if __name__ == "__main__":
    main()
