#!/usr/bin/env python3
"""Mitsuba 3 twin of scenes/bench/large-emitters.toml.

Optional comparison only: Mitsuba is not a dependency of dofray and this
script is not run by CI or the tests. tools/compare/time_to_quality.py
imports `scene_dict` from here.

Setup (Debian 12):

    python3 -m venv /tmp/mitsuba-venv
    /tmp/mitsuba-venv/bin/pip install mitsuba numpy   # 3.9.1 was used
    apt-get install -y libllvm19   # the llvm_ad_rgb variant needs libLLVM 19

Run from the repository root:

    export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so
    /tmp/mitsuba-venv/bin/python tools/compare/mitsuba_large_emitters.py \
        -o /tmp/mi-le.exr
    ./target/release/dofray render scenes/bench/large-emitters.toml \
        --stats -o /tmp/le.exr

The scene matches large-emitters.toml: five spheres and the torus of
torus1600.ply (dofray's transform: scale, then rotation about x, then y,
then z, then translation), each an `area` emitter of the same RGB radiance
(front face only, as dofray's `emissive`: outward on the spheres, the
counter-clockwise winding's side on the mesh), a thin-lens camera (vertical
fov 40 degrees, aperture radius 0.15, focus distance 8 along the view
axis), 640 x 360, box filter, independent sampler, 16 spp, and the path
tracer with max_depth = 1: Mitsuba's and dofray's max_depth both count
path segments, and 1 means "only emitters seen directly by the camera"
(src/render/integrator.rs), so the image is a pure pixel + lens integral.

Prints the time of the render call alone (mi.render plus a sync) and of the
scene load, on stderr. `--compare IMAGE.exr` also prints the relative MSE
(dofray's definition, src/render/mod.rs `relative_mse`) of the Mitsuba
image against a dofray EXR of the same size.
"""

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PLY = os.path.join(ROOT, "scenes", "bench", "torus1600.ply")
sys.path.insert(0, os.path.join(ROOT, "scenes", "bench"))
from mitsuba_bench import render_timed, thinlens_sensor  # noqa: E402  (shared with bench)

# (centre, radius, material) as in large-emitters.toml.
SPHERES = [
    ([-2.2, 0.6, 4.0], 0.6, "warm"),
    ([0.0, 1.0, 0.0], 0.8, "white"),
    ([-1.0, 2.7, -4.0], 0.9, "cool"),
    ([-3.5, 2.2, -8.0], 1.0, "green"),
    ([4.5, 3.0, -12.0], 1.2, "warm"),
]
RADIANCE = {
    "warm": [4.0, 2.6, 1.2],
    "cool": [1.0, 2.2, 4.0],
    "white": [2.0, 2.0, 2.0],
    "green": [1.0, 3.0, 1.2],
}


def scene_dict(mi, width=640, height=360, spp=16):
    """The scene as a Mitsuba dict (`mi` is the mitsuba module, variant set)."""
    T = mi.ScalarTransform4f

    def emitter(mat):
        return {"type": "area",
                "radiance": {"type": "rgb", "value": RADIANCE[mat]}}

    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 1},
        "sensor": thinlens_sensor(mi, fov=40.0, aperture_radius=0.15, focus_distance=8.0,
                                  origin=[0.0, 1.0, 8.0], target=[0.0, 1.0, 0.0],
                                  width=width, height=height, spp=spp),
    }
    for i, (c, r, mat) in enumerate(SPHERES):
        scene[f"sphere{i}"] = {
            "type": "sphere",
            "center": c,
            "radius": r,
            "emitter": emitter(mat),
        }
    # translate = [2.3, -0.4, 1.0], rotate = [70, 0, 25] (x, then y, then z).
    scene["torus"] = {
        "type": "ply",
        "filename": PLY,
        "face_normals": True,
        "to_world": T().translate([2.3, -0.4, 1.0])
        @ T().rotate([0.0, 0.0, 1.0], 25.0)
        @ T().rotate([0.0, 1.0, 0.0], 0.0)
        @ T().rotate([1.0, 0.0, 0.0], 70.0),
        "emitter": emitter("cool"),
    }
    return scene


def relative_mse(x, r):
    """dofray's relMSE: mean over pixels and channels of (x-r)^2/(r^2+0.01)."""
    import numpy as np
    x = np.nan_to_num(np.asarray(x, dtype=np.float64)[..., :3], posinf=0.0, neginf=0.0)
    r = np.nan_to_num(np.asarray(r, dtype=np.float64)[..., :3], posinf=0.0, neginf=0.0)
    return float(np.mean((x - r) ** 2 / (r * r + 0.01)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--output", default="mitsuba_large_emitters.exr")
    ap.add_argument("--variant", default="llvm_ad_rgb",
                    help="llvm_ad_rgb (needs libLLVM 19) or scalar_rgb")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=360)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--compare", metavar="DOFRAY.exr",
                    help="print the relMSE of the Mitsuba image against this EXR")
    args = ap.parse_args()

    t0 = time.perf_counter()
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    mi.set_variant(args.variant)
    # Read before rendering: mi.Bitmap's EXR reader hung after a render
    # with llvm_ad_rgb (3.9.1).
    ref = np.array(mi.Bitmap(args.compare)) if args.compare else None
    img = render_timed(mi, dr, scene_dict(mi, args.width, args.height, args.spp),
                       args.spp, args.seed, args.output, args.variant, t0)
    if args.compare:
        print(f"relMSE(mitsuba, {args.compare}) = "
              f"{relative_mse(np.array(img), ref):.6f}", file=sys.stderr)


if __name__ == "__main__":
    main()
