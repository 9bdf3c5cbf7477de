#!/usr/bin/env python3
"""Mitsuba 3 version of scenes/bench/bench.toml, for a side-by-side timing.

Optional comparison only: Mitsuba is not a dependency of dofray and this
script is not run by CI or the tests.

Setup (Debian 12):

    pip install mitsuba            # 3.9.1 was used for docs/benchmarks.md
    apt-get install -y libllvm19   # the llvm_ad_rgb variant needs libLLVM 19

Run from the repository root (whole-process figures with GNU time):

    /usr/bin/time -f "%U %S %e" python3 scenes/bench/mitsuba_bench.py -o /tmp/mi.exr
    /usr/bin/time -f "%U %S %e" ./target/release/dofray render \
        scenes/bench/bench.toml --stats -o /tmp/b.png

The scene matches bench.toml: five copies of sphere250k.ply (scale 0.8, then
the same translations), a 40 x 40 ground quad at y = 0, diffuse BSDFs with
the same albedos, a 400 W/sr point light, a thin-lens camera (vertical fov
35 degrees, aperture radius 0.08, focus distance 9), 640 x 360, box filter,
independent sampler, 16 spp, and the path tracer with max_depth = 2 (direct
lighting: camera ray, one light sample with its shadow ray and one BSDF
sample, as dofray's integrator with max_depth = 2).

Prints the time of the render call alone (mi.render plus a sync) and of the
scene load (PLY parse + BVH build), on stderr. tools/compare/time_to_quality.py
imports `scene_dict` from here (time to a given relative MSE, docs/benchmarks.md).
"""

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def thinlens_sensor(mi, *, fov, aperture_radius, focus_distance, origin, target,
                    width, height, spp):
    """A dofray thin-lens camera as a Mitsuba sensor: vertical fov in
    degrees, aperture radius and focus distance in scene units, up +y, box
    pixel filter, the independent sampler with `spp` samples per pixel."""
    return {
        "type": "thinlens",
        "fov": fov,
        "fov_axis": "y",
        "aperture_radius": aperture_radius,
        "focus_distance": focus_distance,
        "to_world": mi.ScalarTransform4f().look_at(origin=origin, target=target,
                                                   up=[0.0, 1.0, 0.0]),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "rfilter": {"type": "box"},
        },
        "sampler": {"type": "independent", "sample_count": spp},
    }


def scene_dict(mi, width=640, height=360, spp=16):
    """The scene as a Mitsuba dict (`mi` is the mitsuba module, variant set)."""
    T = mi.ScalarTransform4f
    ply = os.path.join(HERE, "sphere250k.ply")
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 2},
        "sensor": thinlens_sensor(mi, fov=35.0, aperture_radius=0.08, focus_distance=9.0,
                                  origin=[0.0, 2.0, 9.0], target=[0.0, 0.8, 0.0],
                                  width=width, height=height, spp=spp),
        "light": {
            "type": "point",
            "position": [3.0, 8.0, 6.0],
            "intensity": {"type": "rgb", "value": [400.0, 400.0, 400.0]},
        },
        # bench.toml: corner (-20, 0, 20), edges (40, 0, 0) and (0, 0, -40):
        # Mitsuba's rectangle is [-1, 1]^2 in z = 0 with normal +z.
        "ground": {
            "type": "rectangle",
            "to_world": T().scale(20.0) @ T().rotate([1.0, 0.0, 0.0], -90.0),
            "bsdf": {"type": "diffuse",
                     "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}},
        },
    }
    for i, tr in enumerate([[-4.0, 0.8, -2.0], [-2.0, 0.8, 0.0], [0.0, 0.8, 1.5],
                            [2.0, 0.8, 0.0], [4.0, 0.8, -2.0]]):
        scene[f"sphere{i}"] = {
            "type": "ply",
            "filename": ply,
            "to_world": T().translate(tr) @ T().scale(0.8),
            "bsdf": {"type": "diffuse",
                     "reflectance": {"type": "rgb", "value": [0.7, 0.55, 0.4]}},
        }
    return scene


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--output", default="mitsuba_bench.exr")
    ap.add_argument("--variant", default="llvm_ad_rgb",
                    help="llvm_ad_rgb (needs libLLVM 19) or scalar_rgb")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--threads", type=int, default=0,
                    help="worker threads (0 = all cores)")
    args = ap.parse_args()

    t0 = time.perf_counter()
    import drjit as dr
    import mitsuba as mi

    mi.set_variant(args.variant)
    if args.threads > 0:
        dr.set_thread_count(args.threads)
    render_timed(mi, dr, scene_dict(mi, spp=args.spp), args.spp, 0, args.output,
                 args.variant, t0)


def render_timed(mi, dr, scene, spp, seed, output, variant, t0):
    """Loads the scene dict, renders it (evaluated and synchronised),
    writes `output`, and prints the import (from `t0`), load + BVH, render
    and write seconds to stderr; returns the image."""
    t1 = time.perf_counter()
    sc = mi.load_dict(scene)
    t2 = time.perf_counter()
    img = mi.render(sc, spp=spp, seed=seed)
    dr.eval(img)
    dr.sync_thread()
    t3 = time.perf_counter()
    mi.util.write_bitmap(output, img)
    t4 = time.perf_counter()
    print(f"mitsuba {mi.__version__} {variant}: import {t1 - t0:.3f} s, "
          f"load + BVH {t2 - t1:.3f} s, render {t3 - t2:.3f} s, "
          f"write {t4 - t3:.3f} s", file=sys.stderr)
    return img


if __name__ == "__main__":
    main()
