#!/usr/bin/env python3
"""Time to quality: how long dofray and Mitsuba 3 take to reach a relative
MSE of 0.01 and of 0.001 against their own high-spp references.

Optional comparison only: Mitsuba is a measuring instrument, not a
dependency of dofray; this script is not run by CI or the tests.

Setup (Debian 12):

    python3 -m venv /tmp/mitsuba-venv
    /tmp/mitsuba-venv/bin/pip install mitsuba numpy   # 3.9.1 was used
    apt-get install -y libllvm19   # the llvm_ad_rgb variant needs libLLVM 19
    cargo build --release

Run from the repository root (a few minutes per scene on 2 cores):

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so \\
        /tmp/mitsuba-venv/bin/python tools/compare/time_to_quality.py \\
        --scene bench,large-emitters --json /tmp/ttq.json

Scene pairs: `bench` is scenes/bench/bench.toml and the scene of
scenes/bench/mitsuba_bench.py; `large-emitters` is
scenes/bench/large-emitters.toml and tools/compare/mitsuba_large_emitters.py.
Both renderers render at the same --width x --height (default 320 x 180,
to keep the references affordable on a small machine) on --threads
threads.

Method, per scene and renderer (dofray with each --sampler, default sobol,
its default, and stratified; Mitsuba with its default independent sampler):

* Reference: two independent half references A and B (--ref-spp / 2 spp
  each, seeds 1000 and 1001; dofray with the same sampler as the measured
  renders), R = (A + B) / 2. Every relMSE is dofray's
  (src/render/mod.rs `relative_mse`): the mean over pixels and channels of
  (x - r)^2 / (r^2 + 0.01).
* Reference noise: A and B are independent, so relMSE(R, truth) is about
  relMSE(A, B) / 4; since a measured render is independent of R,
  relMSE(x, R) is about relMSE(x, truth) + relMSE(A, B) / 4, and that
  estimate is subtracted from every measured relMSE (printed as "ref
  noise"). The relMSE between the dofray and the Mitsuba references is
  printed too: it checks that the two renderers compute the same image.
* Sweep: spp = 1, 2, 4, ... up to --max-spp, --seeds renders per spp
  (seeds 0, 1, ...); the relMSE and the time at each spp are the means
  over the seeds. A renderer's sweep stops at the first spp whose relMSE
  is below the lowest target. The renderers alternate at each spp, so
  both see the same machine load.
* Times: dofray's render loop as `dofray render --stats` prints it (the
  passes alone: no scene load, BVH build or image write), and the whole
  process's wall time. Mitsuba: mi.render + dr.eval + dr.sync_thread in
  one Python process, scene load excluded; each spp is rendered once
  untimed first, so the JIT kernels are compiled (or loaded from Mitsuba's
  disk cache) before the timed renders. Its "whole process" figure is that
  render time plus the import + load time measured once (Python start not
  included).
* Time to quality: between the two sweep points that bracket the target,
  log(spp) is interpolated linearly in log(relMSE) and log(seconds)
  linearly in log(spp). A target below the first point or beyond the last
  is extrapolated with relMSE ~ 1/spp and marked "~".

The table gives, per scene and renderer, the spp and the seconds at 0.01
and at 0.001, the ratio dofray / Mitsuba of the render-loop seconds, and
the whole-process seconds at 0.001 (the interpolated render time plus the
process's fixed rest, the mean over the two bracketing points) and their
ratio. `--table-from FILE.json` prints the summary and table of an earlier
`--json` run without rendering.
"""

import argparse
import importlib.util
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DOFRAY = os.path.join(ROOT, "target", "release", "dofray")
TARGETS = (0.01, 0.001)
IMPORT_SECONDS = None  # Mitsuba's import + set_variant, measured once

SCENES = {
    "bench": (os.path.join(ROOT, "scenes", "bench", "bench.toml"),
              os.path.join(ROOT, "scenes", "bench", "mitsuba_bench.py")),
    "large-emitters": (os.path.join(ROOT, "scenes", "bench", "large-emitters.toml"),
                       os.path.join(ROOT, "tools", "compare", "mitsuba_large_emitters.py")),
}

STATS = re.compile(r"in ([0-9.]+) s render \+ ([0-9.]+) s load")


def relative_mse(x, r):
    """dofray's relMSE: mean over pixels and channels of (x-r)^2/(r^2+0.01)."""
    x = np.nan_to_num(np.asarray(x, dtype=np.float64)[..., :3], posinf=0.0, neginf=0.0)
    r = np.nan_to_num(np.asarray(r, dtype=np.float64)[..., :3], posinf=0.0, neginf=0.0)
    return float(np.mean((x - r) ** 2 / (r * r + 0.01)))


def read_pfm(path):
    """A colour PFM as a (height, width, 3) float32 array, top row first."""
    with open(path, "rb") as f:
        kind = f.readline().strip()
        if kind != b"PF":
            raise ValueError(f"{path}: not a colour PFM ({kind!r})")
        w, h = (int(v) for v in f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    return np.flipud(data.reshape(h, w, 3)).astype(np.float32)


class Dofray:
    """dofray through its release binary, one process per render."""

    def __init__(self, toml, sampler, args, tmp):
        self.toml, self.sampler, self.args, self.tmp = toml, sampler, args, tmp
        self.name = f"dofray {sampler}"

    def render(self, spp, seed):
        """(image, render-loop seconds, whole-process wall seconds)."""
        out = os.path.join(self.tmp, "dofray.pfm")
        cmd = [DOFRAY, "render", self.toml, "--stats", "-o", out,
               "--width", str(self.args.width), "--height", str(self.args.height),
               "--spp", str(spp), "--seed", str(seed), "--sampler", self.sampler,
               "--threads", str(self.args.threads)]
        t0 = time.perf_counter()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if p.returncode != 0:
            sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
        m = STATS.search(p.stdout + p.stderr)
        if not m:
            sys.exit(f"no render time in the output of {' '.join(cmd)}:\n{p.stdout}{p.stderr}")
        return read_pfm(out), float(m.group(1)), wall


class Mitsuba:
    """Mitsuba 3 in this process: the scene is loaded once."""

    def __init__(self, script, args):
        global IMPORT_SECONDS
        t0 = time.perf_counter()
        import drjit as dr
        import mitsuba as mi
        mi.set_variant(args.variant)
        if IMPORT_SECONDS is None:
            IMPORT_SECONDS = time.perf_counter() - t0
        spec = importlib.util.spec_from_file_location("mitsuba_twin", script)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        self.dr, self.mi, self.args = dr, mi, args
        self.name = "mitsuba independent"
        self.warm = set()
        self.first_call_seconds = {}
        t0 = time.perf_counter()
        # Mitsuba splits a render into passes itself when its wavefront
        # would not fit in memory (the references).
        self.scene = mi.load_dict(mod.scene_dict(mi, args.width, args.height, 1))
        self.load_seconds = time.perf_counter() - t0

    def _render(self, spp, seed):
        t0 = time.perf_counter()
        img = self.mi.render(self.scene, spp=spp, seed=seed)
        self.dr.eval(img)
        self.dr.sync_thread()
        t = time.perf_counter() - t0
        return np.array(img)[..., :3].astype(np.float32), t

    def render(self, spp, seed):
        if spp not in self.warm:
            _, t = self._render(spp, 999_999)
            self.first_call_seconds[spp] = t
            self.warm.add(spp)
        img, t = self._render(spp, seed)
        return img, t, t + IMPORT_SECONDS + self.load_seconds


def crossing(points, target):
    """(spp, seconds, wall seconds, exact) where relMSE reaches target.

    points: [(spp, relmse, seconds, wall)] by increasing spp."""
    pts = [p for p in points if p[1] > 0 and math.isfinite(p[1])]
    if not pts:
        return None
    for (s0, e0, t0, w0), (s1, e1, t1, w1) in zip(pts, pts[1:]):
        if e0 > target >= e1:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            ls = math.log(s0) + f * (math.log(s1) - math.log(s0))
            g = (ls - math.log(s0)) / (math.log(s1) - math.log(s0))
            t = math.exp(math.log(t0) + g * (math.log(t1) - math.log(t0)))
            # Whole process = render time + the fixed rest (start, load, write).
            w = t + ((w0 - t0) + (w1 - t1)) / 2
            return math.exp(ls), t, w, True
    # Not bracketed: relMSE ~ 1/spp from the nearest point, render time ~ spp.
    s, e, t, w = pts[0] if pts[0][1] <= target else pts[-1]
    k = e / target
    return s * k, t * k, w - t + t * k, False


def run_scene(key, args, tmp):
    toml, script = SCENES[key]
    half = args.ref_spp // 2
    renderers = [Dofray(toml, s, args, tmp) for s in args.sampler] + [Mitsuba(script, args)]
    res = {"scene": key, "renderers": {}}
    print(f"\n== {key}: {args.width}x{args.height}, references 2 x {half} spp, "
          f"load average {os.getloadavg()[0]:.2f}", flush=True)
    refs = {}
    for r in renderers:
        t0 = time.perf_counter()
        a = r.render(half, 1000)[0]
        b = r.render(half, 1001)[0]
        ref = (a.astype(np.float64) + b) / 2
        noise = relative_mse(a, b) / 4
        refs[r.name] = ref
        res["renderers"][r.name] = {"ref_noise": noise, "points": []}
        print(f"{r.name}: reference {time.perf_counter() - t0:.1f} s, "
              f"ref noise relMSE(A,B)/4 = {noise:.3g}", flush=True)
    mref = refs["mitsuba independent"]
    for r in renderers[:-1]:
        c = relative_mse(refs[r.name], mref)
        res["renderers"][r.name]["relmse_vs_mitsuba_ref"] = c
        print(f"relMSE({r.name} reference, mitsuba reference) = {c:.3g} "
              f"(noise of the two references: "
              f"{res['renderers'][r.name]['ref_noise'] + res['renderers']['mitsuba independent']['ref_noise']:.3g})")
    active = list(renderers)
    spp = 1
    while active and spp <= args.max_spp:
        for r in list(active):
            errs, ts, ws = [], [], []
            for seed in range(args.seeds):
                img, t, w = r.render(spp, seed)
                errs.append(relative_mse(img, refs[r.name]))
                ts.append(t)
                ws.append(w)
            info = res["renderers"][r.name]
            raw = float(np.mean(errs))
            cor = raw - info["ref_noise"]
            pt = (spp, cor, float(np.mean(ts)), float(np.mean(ws)))
            info["points"].append({"spp": spp, "relmse_raw": raw, "relmse": cor,
                                   "seconds": pt[2], "wall_seconds": pt[3],
                                   "seconds_each": ts})
            print(f"  {r.name:22s} spp {spp:5d}: relMSE {cor:.4g} (raw {raw:.4g}), "
                  f"render {pt[2]:.3f} s, process {pt[3]:.3f} s", flush=True)
            if cor < min(TARGETS):
                active.remove(r)
        spp *= 2
    mit = renderers[-1]
    res["mitsuba_setup_seconds"] = IMPORT_SECONDS
    res["mitsuba_load_seconds"] = mit.load_seconds
    res["mitsuba_first_call_seconds"] = mit.first_call_seconds
    res["load_average_end"] = os.getloadavg()
    for r in renderers:
        info = res["renderers"][r.name]
        pts = [(p["spp"], p["relmse"], p["seconds"], p["wall_seconds"])
               for p in info["points"]]
        info["at"] = {str(t): crossing(pts, t) for t in TARGETS}
    return res


def fmt(c, i, digits):
    if c is None:
        return "-"
    return ("" if c[3] else "~") + f"{c[i]:.{digits}f}"


def table(results):
    lines = ["| scene | renderer | spp @ 0.01 | s @ 0.01 | spp @ 0.001 | s @ 0.001 "
             "| dofray / Mitsuba @ 0.01 | @ 0.001 | process s @ 0.001 "
             "| process dofray / Mitsuba @ 0.001 |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for res in results:
        m = res["renderers"]["mitsuba independent"]["at"]
        for name, info in res["renderers"].items():
            a, b = info["at"]["0.01"], info["at"]["0.001"]
            if name.startswith("dofray") and a and b and m["0.01"] and m["0.001"]:
                ratio = (f"{a[1] / m['0.01'][1]:.2f}", f"{b[1] / m['0.001'][1]:.2f}",
                         f"{b[2] / m['0.001'][2]:.2f}")
            else:
                ratio = ("-", "-", "-")
            lines.append(f"| {res['scene']} | {name} | {fmt(a, 0, 1)} | {fmt(a, 1, 3)} "
                         f"| {fmt(b, 0, 1)} | {fmt(b, 1, 3)} | {ratio[0]} | {ratio[1]} "
                         f"| {fmt(b, 2, 3)} | {ratio[2]} |")
    return "\n".join(lines)


def summary(meta, results):
    la0, la1 = meta["load_average_start"], meta["load_average_end"]
    a = meta["args"]
    print(f"\n{a['width']}x{a['height']}, {a['threads']} threads, {a['seeds']} seeds per spp, "
          f"references 2 x {a['ref_spp'] // 2} spp; load average (1, 5, 15 min) "
          f"at start {la0[0]:.2f} {la0[1]:.2f} {la0[2]:.2f}, at end "
          f"{la1[0]:.2f} {la1[1]:.2f} {la1[2]:.2f}; {meta['seconds']:.0f} s in all")
    for res in results:
        for name, info in res["renderers"].items():
            extra = (f", vs Mitsuba's reference {info['relmse_vs_mitsuba_ref']:.3g}"
                     if "relmse_vs_mitsuba_ref" in info else "")
            print(f"{res['scene']}, {name}: reference noise {info['ref_noise']:.3g}{extra}")
        print(f"{res['scene']}, mitsuba: import {res['mitsuba_setup_seconds']:.2f} s, "
              f"load {res['mitsuba_load_seconds']:.2f} s")
    print("(~: extrapolated with relMSE ~ 1/spp, the target not bracketed by the sweep; "
          "process s: dofray's whole process, Mitsuba's render + import + load)\n")
    print(table(results))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="bench,large-emitters",
                    help="comma-separated: " + ", ".join(SCENES))
    ap.add_argument("--sampler", default="sobol,stratified",
                    help="dofray samplers, comma-separated")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=180)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=3, help="renders per spp")
    ap.add_argument("--max-spp", type=int, default=1024)
    ap.add_argument("--ref-spp", type=int, default=4096,
                    help="spp of a reference (two halves of REF_SPP/2)")
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--json", help="write every measurement to this file")
    ap.add_argument("--table-from", metavar="JSON",
                    help="print the summary and table of an earlier --json file, render nothing")
    args = ap.parse_args()
    if args.table_from:
        with open(args.table_from) as f:
            meta = json.load(f)
        summary(meta, meta["results"])
        return
    args.sampler = args.sampler.split(",")
    if not os.path.exists(DOFRAY):
        sys.exit(f"{DOFRAY} missing: run `cargo build --release` first")
    results = []
    t0 = time.perf_counter()
    la0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        for key in args.scene.split(","):
            if key not in SCENES:
                sys.exit(f"unknown scene {key!r}: one of {', '.join(SCENES)}")
            results.append(run_scene(key, args, tmp))
    meta = {"args": vars(args), "load_average_start": la0,
            "load_average_end": os.getloadavg(), "seconds": time.perf_counter() - t0,
            "results": results}
    summary(meta, results)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(meta, f, indent=1)


if __name__ == "__main__":
    main()
