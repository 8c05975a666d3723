#!/usr/bin/env python3
"""Parity and benchmark harness: `idtrack eval` against py-motmetrics on the same files.

Subcommands
  parity --idtrack BIN [--cases N]   score the TUD files shipped in the motmetrics package and N
                                     random position scenarios with both tools; print one line per
                                     case and `parity: P passed, F failed`; exit 1 on any failure.
  gen --seed S --out DIR             write one random scenario (gt.csv, hyp.csv) into DIR.
  gen-large --frames F --objects N --out DIR   the benchmark input.
  py-eval --gt GT --hyp HYP --format motchallenge|positions [--thr T]   py-motmetrics alone (JSON).
  bench --idtrack BIN --dir DIR [--runs-rust R] [--runs-py P]   time both on DIR/{gt,hyp}.csv.

Distances are computed the same way on both sides: for boxes, py-motmetrics' `iou_matrix`
(1 - IoU, NaN above the threshold); for positions, `sqrt(norm2squared_matrix(o, h, max_d2=T**2))`,
i.e. Euclidean metres, which is what `compare_to_groundtruth(..., 'euc', distth=T)` computes.
The LAP solver is pinned to scipy (the only one installed in the parity venv).
"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

KEYS_COUNT = [
    "num_frames", "num_matches", "num_switches", "num_transfer", "num_ascend", "num_migrate",
    "num_false_positives", "num_misses", "num_detections", "num_objects", "num_predictions",
    "num_unique_objects", "mostly_tracked", "partially_tracked", "mostly_lost",
    "num_fragmentations", "idtp", "idfp", "idfn",
]
KEYS_FLOAT = ["mota", "motp", "precision", "recall", "idp", "idr", "idf1"]
TOL = 1e-9


def mm_import():
    import motmetrics as mm
    mm.lap.default_solver = "scipy"
    return mm


# ----------------------------------------------------------------------------------------------
# py-motmetrics side
def py_metrics(acc):
    mm = mm_import()
    mh = mm.metrics.create()
    r = mh.compute(acc, metrics=KEYS_COUNT + KEYS_FLOAT, return_dataframe=False)
    return {k: float(v) for k, v in r.items()}


def py_motchallenge(gt, hyp, thr):
    mm = mm_import()
    df_gt = mm.io.loadtxt(gt, fmt="mot15-2D")
    df_hyp = mm.io.loadtxt(hyp, fmt="mot15-2D")
    acc = mm.utils.compare_to_groundtruth(df_gt, df_hyp, "iou", distth=thr)
    return py_metrics(acc)


def read_positions(path):
    """frame -> list of (id, x, y) in file order; frames with only a marker row map to []."""
    frames = {}
    with open(path, newline="") as f:
        rows = csv.reader(line for line in f if line.strip() and not line.startswith("#"))
        header = [c.strip().lower() for c in next(rows, [])]
        if not header:
            return frames
        ci, cf, cx, cy = (header.index(c) for c in ("id", "frame", "x", "y"))
        for r in rows:
            fr = int(r[cf])
            lst = frames.setdefault(fr, [])
            if r[ci].strip() == "":
                continue
            lst.append((int(r[ci]), float(r[cx]), float(r[cy])))
    return frames


def py_positions(gt, hyp, thr):
    """Same loop as mm.utils.compare_to_groundtruth, with Euclidean distances in metres."""
    mm = mm_import()
    g, h = read_positions(gt), read_positions(hyp)
    acc = mm.MOTAccumulator()
    for fid in sorted(set(g) | set(h)):
        go, ho = g.get(fid, []), h.get(fid, [])
        oids = [o[0] for o in go]
        hids = [o[0] for o in ho]
        dists = np.empty((0, 0))
        if go and ho:
            op = np.array([[o[1], o[2]] for o in go])
            hp = np.array([[o[1], o[2]] for o in ho])
            dists = np.sqrt(mm.distances.norm2squared_matrix(op, hp, max_d2=thr ** 2))
        acc.update(oids, hids, dists, frameid=fid)
    return py_metrics(acc)


# ----------------------------------------------------------------------------------------------
# idtrack side
def rust_metrics(binary, gt, hyp, fmt, thr):
    flag = "--iou" if fmt == "motchallenge" else "--max-dist"
    out = subprocess.run(
        [binary, "eval", "--gt", gt, "--hyp", hyp, "--format", fmt, flag, repr(thr), "--json", "-"],
        capture_output=True, text=True,
    )
    if out.returncode != 0:
        raise RuntimeError(f"idtrack eval failed: {out.stderr.strip()}")
    return json.loads(out.stdout)


def compare(py, rs):
    """List of differences (empty = equal). JSON null stands for py's NaN / +-inf."""
    bad = []
    for k in KEYS_COUNT:
        p, r = py[k], rs.get(k)
        if r is None or p != float(int(p)) or int(p) != r:
            bad.append(f"{k}: py {p} idtrack {r}")
    for k in KEYS_FLOAT:
        p, r = py[k], rs.get(k)
        if not math.isfinite(p) or r is None:
            if math.isfinite(p) or r is not None:
                bad.append(f"{k}: py {p} idtrack {r}")
        elif abs(p - r) > TOL:
            bad.append(f"{k}: py {p!r} idtrack {r!r} (diff {abs(p - r):.3g})")
    return bad


# ----------------------------------------------------------------------------------------------
# Random scenarios: people walking (with explicit crossings), entering and leaving (gaps in the
# ground truth), a simulated tracker with misses, noise, fragmentation (new id after a gap), ID
# swaps between close people, tracks jumping to a neighbour, and clutter.
def gen_scenario(seed, n_people=None, n_frames=None, always_present=False):
    rng = np.random.default_rng(seed)
    n_people = int(n_people or rng.integers(2, 41))
    n_frames = int(n_frames or rng.integers(60, 400))
    quantise = seed % 7 == 3  # grid positions: many equal distances (tie-breaking parity)
    area = float(rng.uniform(4.0, 12.0))
    dt = 0.1
    pos = np.zeros((n_frames, n_people, 2))
    n_cross = n_people // 3
    for i in range(n_people):
        if i < 2 * n_cross:  # crossing pairs: straight lines through a common point at a common time
            k = i // 2
            crng = np.random.default_rng(seed * 1000 + k)
            c = crng.uniform(0.3 * area, 0.7 * area, 2)
            tc = crng.integers(0, n_frames)
            ang = crng.uniform(0, 2 * np.pi) + (i % 2) * crng.uniform(0.5, 2.5)
            v = rng.uniform(0.4, 1.4) * np.array([np.cos(ang), np.sin(ang)])
            t = np.arange(n_frames) - tc
            pos[:, i] = c + np.outer(t * dt, v)
        else:  # wandering walk
            p = rng.uniform(0, area, 2)
            ang = rng.uniform(0, 2 * np.pi)
            sp = rng.uniform(0.2, 1.5)
            for t in range(n_frames):
                ang += rng.normal(0, 0.2)
                p = p + sp * dt * np.array([np.cos(ang), np.sin(ang)])
                for d in range(2):
                    if p[d] < 0 or p[d] > area:
                        ang = np.pi - ang if d == 0 else -ang
                        p[d] = min(max(p[d], 0), area)
                pos[t, i] = p
    if quantise:
        pos = np.round(pos * 4) / 4
    present = np.ones((n_frames, n_people), dtype=bool)
    if not always_present:
        for i in range(n_people):
            for _ in range(rng.integers(0, 3)):  # leave and come back with the same id
                a = rng.integers(0, n_frames)
                present[a:a + rng.integers(1, 40), i] = False
    p_det = rng.uniform(0.7, 0.99)
    sigma = rng.uniform(0.02, 0.3)
    frag_after = rng.integers(1, 6)
    p_swap = rng.uniform(0.0, 0.3)
    p_jump = rng.uniform(0.0, 0.02)
    clutter = rng.uniform(0.0, 2.0)
    next_id = [1000]

    def new_id():
        next_id[0] += 1
        return next_id[0]

    track = [new_id() for _ in range(n_people)]
    miss_streak = [0] * n_people
    jump = {}  # person -> (other person, frames left)
    ghosts = []  # [id, pos, vel, frames left]
    gt_rows, hyp_rows = [], []
    for t in range(n_frames):
        here = [i for i in range(n_people) if present[t, i]]
        for i in here:
            gt_rows.append((t, i + 1, pos[t, i, 0], pos[t, i, 1]))
        # swaps between people closer than 0.8 m
        for a in here:
            for b in here:
                if a < b and np.linalg.norm(pos[t, a] - pos[t, b]) < 0.8 and rng.random() < p_swap:
                    track[a], track[b] = track[b], track[a]
        frame_h = []
        for i in here:
            if i not in jump and rng.random() < p_jump and len(here) > 1:
                j = min((k for k in here if k != i), key=lambda k: np.linalg.norm(pos[t, k] - pos[t, i]))
                jump[i] = (j, int(rng.integers(1, 15)))
            if i in jump:
                j, left = jump[i]
                if present[t, j]:
                    q = pos[t, j] + rng.normal(0, sigma, 2)
                    frame_h.append((track[i], q))
                jump[i] = (j, left - 1)
                if left <= 1:
                    del jump[i]
                continue
            if rng.random() < p_det:
                if miss_streak[i] >= frag_after:
                    track[i] = new_id()
                miss_streak[i] = 0
                q = pos[t, i] + rng.normal(0, sigma, 2)
                if rng.random() < 0.03:
                    q = q + rng.normal(0, 1.0, 2)  # outlier, often beyond the gate
                frame_h.append((track[i], q))
            else:
                miss_streak[i] += 1
        for _ in range(rng.poisson(clutter * 0.3)):
            base = pos[t, rng.choice(here)] if here and rng.random() < 0.5 else rng.uniform(0, area, 2)
            ghosts.append([new_id(), base + rng.normal(0, 0.5, 2), rng.normal(0, 0.3, 2), int(rng.integers(1, 20))])
        for g in ghosts:
            g[1] = g[1] + g[2] * dt
            frame_h.append((g[0], g[1].copy()))
            g[3] -= 1
        ghosts = [g for g in ghosts if g[3] > 0]
        order = rng.permutation(len(frame_h))
        for k in order:
            hid, q = frame_h[k]
            if quantise:
                q = np.round(q * 4) / 4
            hyp_rows.append((t, hid, q[0], q[1]))
    return gt_rows, hyp_rows, n_frames


def write_positions(path, rows, n_frames, markers=True):
    seen = {r[0] for r in rows}
    with open(path, "w") as f:
        f.write("frame,id,x,y\n")
        by_frame = {}
        for r in rows:
            by_frame.setdefault(r[0], []).append(r)
        for t in range(n_frames):
            if t not in seen:
                if markers:
                    f.write(f"{t},,,\n")
                continue
            for r in by_frame[t]:
                f.write(f"{r[0]},{r[1]},{float(r[2])!r},{float(r[3])!r}\n")


def motchallenge_files():
    import motmetrics as mm
    base = os.path.join(os.path.dirname(mm.__file__), "data")
    return [(name, os.path.join(base, name, "gt.txt"), os.path.join(base, name, "test.txt"))
            for name in ("TUD-Campus", "TUD-Stadtmitte")]


def cmd_parity(a):
    cases = []
    for name, gt, hyp in motchallenge_files():
        for thr in (0.5, 0.3, 0.8):
            cases.append((f"{name} iou {thr}", gt, hyp, "motchallenge", thr))
    work = tempfile.mkdtemp(prefix="idtrack-parity-")
    for seed in range(a.cases):
        d = os.path.join(work, f"s{seed}")
        os.makedirs(d)
        g, h, n = gen_scenario(seed)
        write_positions(os.path.join(d, "gt.csv"), g, n)
        write_positions(os.path.join(d, "hyp.csv"), h, n)
        thr = 0.75 if seed % 3 else 0.4
        cases.append((f"random seed {seed} ({len(g)} gt rows, {len(h)} hyp rows) max-dist {thr}",
                      os.path.join(d, "gt.csv"), os.path.join(d, "hyp.csv"), "positions", thr))
    # Edge cases: empty hypothesis file, empty ground truth, only empty frames.
    d = os.path.join(work, "edge")
    os.makedirs(d)
    g, h, n = gen_scenario(12345, n_people=3, n_frames=30)
    write_positions(os.path.join(d, "gt.csv"), g, n)
    write_positions(os.path.join(d, "hyp.csv"), h, n)
    write_positions(os.path.join(d, "none.csv"), [], n)
    open(os.path.join(d, "empty.csv"), "w").close()
    for label, gt, hyp in [("no hypotheses (empty frames)", "gt.csv", "none.csv"),
                           ("no hypotheses (empty file)", "gt.csv", "empty.csv"),
                           ("no ground truth", "none.csv", "hyp.csv"),
                           ("nothing at all", "none.csv", "none.csv")]:
        cases.append((label, os.path.join(d, gt), os.path.join(d, hyp), "positions", 0.75))

    passed = failed = 0
    for label, gt, hyp, fmt, thr in cases:
        try:
            py = py_motchallenge(gt, hyp, thr) if fmt == "motchallenge" else py_positions(gt, hyp, thr)
            rs = rust_metrics(a.idtrack, gt, hyp, fmt, thr)
            bad = compare(py, rs)
        except Exception as e:  # a crash on either side is a failure, not a skip
            bad = [f"error: {e}"]
        if bad:
            failed += 1
            print(f"FAIL {label}")
            for b in bad:
                print(f"     {b}")
        else:
            passed += 1
            print(f"ok   {label}: mota {py['mota']:.4f} motp {py['motp']:.4f} idf1 {py['idf1']:.4f} "
                  f"switches {int(py['num_switches'])}")
    print(f"parity: {passed} passed, {failed} failed")
    return 1 if failed else 0


def cmd_gen(a):
    os.makedirs(a.out, exist_ok=True)
    g, h, n = gen_scenario(a.seed)
    write_positions(os.path.join(a.out, "gt.csv"), g, n)
    write_positions(os.path.join(a.out, "hyp.csv"), h, n)


def cmd_gen_large(a):
    os.makedirs(a.out, exist_ok=True)
    g, h, n = gen_scenario(a.seed, n_people=a.objects, n_frames=a.frames, always_present=True)
    write_positions(os.path.join(a.out, "gt.csv"), g, n)
    write_positions(os.path.join(a.out, "hyp.csv"), h, n)
    print(f"wrote {len(g)} gt rows and {len(h)} hyp rows over {n} frames to {a.out}")


def cmd_py_eval(a):
    if a.format == "motchallenge":
        r = py_motchallenge(a.gt, a.hyp, a.thr if a.thr is not None else 0.5)
    else:
        r = py_positions(a.gt, a.hyp, a.thr if a.thr is not None else 0.75)
    print(json.dumps(r))


def cmd_bench(a):
    gt, hyp = os.path.join(a.dir, "gt.csv"), os.path.join(a.dir, "hyp.csv")
    rust_cmd = [a.idtrack, "eval", "--gt", gt, "--hyp", hyp, "--format", "positions", "--json", "-"]
    py_cmd = [sys.executable, os.path.abspath(__file__), "py-eval", "--gt", gt, "--hyp", hyp,
              "--format", "positions"]

    def timed(cmd, runs):
        """Wall-clock and CPU (user + sys of the child) seconds per run."""
        import resource
        wall, cpu, out = [], [], None
        for _ in range(runs):
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            r = subprocess.run(cmd, capture_output=True, text=True, check=True)
            wall.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
            out = json.loads(r.stdout)
        return wall, cpu, out

    rw, rc, rs = timed(rust_cmd, a.runs_rust)
    pw, pc, py = timed(py_cmd, a.runs_py)
    bad = compare(py, rs)
    med = statistics.median
    rows = sum(1 for _ in open(gt)) - 1, sum(1 for _ in open(hyp)) - 1
    print(f"input: {a.dir} ({rows[0]} gt rows, {rows[1]} hyp rows, {int(py['num_frames'])} frames), "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| tool                        | runs | median wall (s) | median CPU (s) | min wall (s) |")
    print("|-----------------------------|------|-----------------|----------------|--------------|")
    print(f"| idtrack eval                | {len(rw):>4} | {med(rw):>15.3f} | {med(rc):>14.3f} | {min(rw):>12.3f} |")
    print(f"| py-motmetrics 1.4.0 (scipy) | {len(pw):>4} | {med(pw):>15.3f} | {med(pc):>14.3f} | {min(pw):>12.3f} |")
    print(f"speed-up, median wall: {med(pw) / med(rw):.1f}x; median CPU: {med(pc) / med(rc):.1f}x")
    print("results equal: " + ("yes" if not bad else "NO: " + "; ".join(bad)))
    return 0 if not bad else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("parity")
    p.add_argument("--idtrack", required=True)
    p.add_argument("--cases", type=int, default=30)
    p = sub.add_parser("gen")
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--out", required=True)
    p = sub.add_parser("gen-large")
    p.add_argument("--frames", type=int, default=10000)
    p.add_argument("--objects", type=int, default=20)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--out", required=True)
    p = sub.add_parser("py-eval")
    p.add_argument("--gt", required=True)
    p.add_argument("--hyp", required=True)
    p.add_argument("--format", choices=["motchallenge", "positions"], required=True)
    p.add_argument("--thr", type=float)
    p = sub.add_parser("bench")
    p.add_argument("--idtrack", required=True)
    p.add_argument("--dir", required=True)
    p.add_argument("--runs-rust", type=int, default=10)
    p.add_argument("--runs-py", type=int, default=3)
    a = ap.parse_args()
    fn = {"parity": cmd_parity, "gen": cmd_gen, "gen-large": cmd_gen_large, "py-eval": cmd_py_eval,
          "bench": cmd_bench}[a.cmd]
    sys.exit(fn(a) or 0)


if __name__ == "__main__":
    main()
