"""Error per sample and time to equal error: dofray against Blender 5.0's
Cycles, each on its own reference, on three scenes made in Blender.
An optional measuring instrument: not used by CI or the tests.

Setup (bpy 5.0.0 is Blender 5.0 as a CPython 3.11 module; no Blender binary):

    python3.11 -m venv /root/.cache/dofray-bpy/venv
    /root/.cache/dofray-bpy/venv/bin/pip install bpy==5.0.0 numpy
    cargo build --release

Run from the repository root:

    /root/.cache/dofray-bpy/venv/bin/python tools/compare/cycles_error.py \\
        [--scenes still_life,indoor,lights_behind_glass] [--spp 16,64,256]
        [--ref-spp 1024] [--scale 1.0] [--out /tmp/cycles-error]
        [--dofray target/release/dofray] [--dofray-args "--lens-light-sampling true"]
        [--dofray-ref-args ARGS] [--threads 2] [--bounces 12]
        [--skip-cycles] [--skip-dofray] [--reuse] [--only-lights Bead,Point]

    # quick: --scale 0.5 --spp 16,64 --ref-spp 256

What it does, per scene:

1. Builds the scene in bpy from the factory settings (`use_empty`), saves
   it as OUT/NAME.blend and exports OUT/NAME.glb with Blender's glTF
   exporter (GLB, +Y up, modifiers applied, camera, KHR_lights_punctual,
   emissive strength; lighting mode "SPEC", the exporter's default:
   point/spot W -> cd = W / 4pi * 683, sun W/m^2 -> lux = * 683, which
   dofray's importer divides by 683 again, src/import/gltf: the same
   W/sr and W/m^2 as Cycles). The scenes keep to what glTF carries: no
   world (black), no area lights (emissive meshes instead), point lights
   of radius 0, a sun of angle 0, single-scattering GGX in the .blend
   (dofray has no multiple-scattering GGX), glass with a glTF "Thickness"
   (KHR_materials_volume, so dofray refracts), and every emissive plane
   is the front face of a closed box (Cycles' mesh emission is two-sided,
   dofray's front-face only).
     still_life          720x480, 50 mm f/1.8 focused on Suzanne: red plastic,
                         Suzanne (subdivided, clay), glass (ior 1.45),
                         gold spheres, extruded text, floor; four emissive
                         beads ~15 m behind (radiance 3000..15000, one seen
                         through the glass ball), an emissive softbox, a 60 W
                         point light.
     indoor              720x480, 50 mm f/2 focused on the mug: a closed room
                         with a window; a 4 W/m^2 sun and an emissive sky
                         quad outside; a table lamp (15 W point light in a
                         shade); mug, book, apple, glass paperweight on a table.
     lights_behind_glass 720x480, 50 mm f/1.4 focused on Suzanne: 40 tiny
                         emissive beads (radiance 2000..6000) on a string
                         behind a glass pane, a mirror behind them (seen through
                         the pane), a glass ball, a 60 W point light, diffuse
                         Suzanne on a pedestal.
2. Cycles renders OUT/NAME.blend (opened again) on the CPU, --threads
   threads: no denoising, no adaptive sampling, no clamping, filter glossy
   0, light threshold 0, caustics on, box filter 1 px, Standard view
   transform, linear float EXR, --bounces B of every kind (12, Blender's
   default total), default (tabulated Sobol) pattern, light tree on; DOF
   from the camera (focus object, f-stop). Seed 1 for the --spp renders.
3. dofray renders OUT/NAME.glb through OUT/NAME/dofray.toml: `[[shapes]]
   type = "gltf"`, `[camera] from_gltf = "Camera"`, f_number and the focus
   object's origin (`focus_on = { name = ..., point = "origin" }`, as
   Blender focuses), box filter, max_depth = B + 2 (dofray counts path
   segments: direct light is 2, Cycles' 0 bounces), no environment,
   `--aov ""` (beauty only), --threads threads, seed 1, plus --dofray-args.
4. References, per renderer: two half references of --ref-spp / 2 spp,
   seeds 1001 and 1002 (dofray: with --dofray-ref-args, default the same
   as --dofray-args), R = (A + B) / 2.
5. Metrics of each render x against its own renderer's R:
   - relMSE = mean over pixels and channels of (x - R)^2 / (R^2 + 0.01)
     (eps = 1e-2, as dofray's `relative_mse`), and "block relMSE", the
     same of the 4x4 block means (the low-frequency error that a denoiser
     or the eye leaves);
   - "worst 0.1% px share": the part of relMSE's sum in the 0.1 % of
     pixels with the largest error. On these scenes (bokeh of lights of
     radiance 1e3..1e4, R itself noisy there, R ~ 0 where the truth is
     not) it is often > 0.9: relMSE is then one or two pixels' luck, not
     the image's noise;
   - so also relMSE* = mean of (x - R)^2 / (D^2 + 0.01), D = the 5x5 box
     filtered mean of both renderers' R (a denominator that the
     reference's noise does not make ~0), and "net*" = relMSE* minus the
     reference's own noise relMSE*(A, B) / 4 (x is independent of R, so
     E relMSE*(x, R) = error of x + error of R); "block net*" likewise on
     4x4 block means; "trimmed net*": net* without the 0.1 % of pixels of
     largest error (the noise of the image, not of its few fireflies:
     rare bright caustic samples, e.g. floor -> glass ball -> bead, carry
     most of relMSE here in both renderers); "share Y*>10": the part of
     net*'s sum in pixels whose D has luminance > 10 (bokeh discs, glints);
   - brightest: the largest pixel luminance (Rec. 709); mean Y.
   Times: Cycles "time" = first "Sample" stats message to the end of
   render.render() (path tracing only), "wall" = render.render() (with
   sync and BVH build; .blend load excluded); dofray "time" = what it
   prints ("in X s render + Y s load"), "wall" = the whole process.
   Per spp, dofray / Cycles: relMSE, net* relMSE (the error per sample),
   block net*, time, and net* x time (time to equal error: < 1 means
   dofray gets there first; valid where relMSE ~ 1/spp, i.e. where the
   ratio of the two renderers' error stays flat across spp).
   Mean luminance of both references side by side (all pixels, and those
   with D's luminance <= 10): a difference of more than a few % means the
   scenes differ (units, export conventions) or the BSDF models do
   (Blender 4+'s Principled BSDF is about 3 % darker than dofray's
   `principled` on rough dielectrics under direct light).
   Renderer differences by design that show here: dofray's `principled`
   clamps roughness 0 to alpha = 1e-3 (docs/import.md, src/shading/
   material/principled.rs), so its smooth glass and mirrors reflect and
   refract point lights (glints, caustics: rare, very bright samples),
   which Cycles' delta lobes cannot; Cycles' mesh emission is two-sided.

Files: OUT/NAME.blend, OUT/NAME.glb; OUT/NAME/s<scale>/cycles_<spp>.exr,
cycles_ref<N>a/b.exr, dofray_<spp>[_<hash of dofray args>].exr,
dofray_ref<N>a/b[_hash].exr, times.json (seconds and load average per
image), preview_ref.png (Cycles | dofray references, clipped sRGB),
errmap_<spp>[_hash].png (per-pixel relMSE*, Cycles | dofray, log10 from
-4 black to +2 white). --reuse takes images (and their times) that
exist instead of rendering them. EXRs are read with bpy (images.load).
"""
import argparse
import hashlib
import contextlib
import io
import json
import math
import os
import re
import shlex
import subprocess
import sys
import time

import bpy
import numpy as np
from mathutils import Vector

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LUMA = np.array([0.2126, 0.7152, 0.0722])
EPS = 1e-2  # relMSE denominator: ref^2 + EPS
BLOCK = 4  # block relMSE: BLOCK x BLOCK means
SMOOTH = 2  # relMSE*: denominator box-filtered over (2 SMOOTH + 1)^2 pixels
BRIGHT = 10.0  # the error share of pixels brighter than this (bokeh, glints)
TRIM = 1e-3  # trimmed net*: without this fraction of the pixels, the worst
SEED, REF_SEEDS = 1, (1001, 1002)


def parse_args():
    p = argparse.ArgumentParser(prog="cycles_error.py", description=__doc__.split("\n")[0])
    p.add_argument("--scenes", default="still_life,indoor,lights_behind_glass")
    p.add_argument("--spp", default="16,64,256")
    p.add_argument("--ref-spp", type=int, default=1024, help="total of the two half references")
    p.add_argument("--scale", type=float, default=1.0, help="image size factor")
    p.add_argument("--out", default="/tmp/cycles-error")
    p.add_argument("--dofray", default=os.path.join(ROOT, "target", "release", "dofray"))
    p.add_argument("--dofray-args", default="", help="extra arguments of dofray render")
    p.add_argument("--dofray-ref-args", default=None,
                   help="extra arguments of dofray's reference renders (default: --dofray-args)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--bounces", type=int, default=12, help="Cycles bounces; dofray max_depth = +2")
    p.add_argument("--skip-cycles", action="store_true")
    p.add_argument("--skip-dofray", action="store_true")
    p.add_argument("--reuse", action="store_true", help="reuse existing images in OUT")
    p.add_argument("--only-lights", metavar="NAMES", default="",
                   help="keep only the lights and emitters whose object names contain one of "
                        "these comma-separated strings (e.g. Bead), the others off; the scene "
                        "files become NAME-only-NAMES.*: one light group's share of the error")
    a = p.parse_args()
    a.spp = [int(s) for s in a.spp.split(",") if s]
    a.scenes = [s for s in a.scenes.split(",") if s]
    a.only_lights = [s for s in a.only_lights.split(",") if s]
    if a.dofray_ref_args is None:
        a.dofray_ref_args = a.dofray_args
    unknown = [s for s in a.scenes if s not in SCENES]
    if unknown:
        p.error(f"unknown scene(s) {unknown}; they are {list(SCENES)}")
    if a.ref_spp < 2 or a.ref_spp % 2:
        p.error("--ref-spp must be even (two half references)")
    return a


# ---------------------------------------------------------------- building

def material(name, base=(0.8, 0.8, 0.8), metallic=0.0, roughness=0.5, transmission=0.0,
             ior=1.5, emission=None, strength=0.0, thickness=None):
    """A Principled BSDF material (single-scattering GGX). thickness:
    the glTF Material Output group's Thickness (KHR_materials_volume)."""
    mat = bpy.data.materials.new(name)
    nt = mat.node_tree
    b = nt.nodes["Principled BSDF"]
    b.distribution = "GGX"
    i = b.inputs
    i["Base Color"].default_value = (*base, 1.0)
    i["Metallic"].default_value = metallic
    i["Roughness"].default_value = roughness
    i["Transmission Weight"].default_value = transmission
    i["IOR"].default_value = ior
    if emission is not None:
        i["Emission Color"].default_value = (*emission, 1.0)
        i["Emission Strength"].default_value = strength
    if thickness is not None:
        g = bpy.data.node_groups.get("glTF Material Output")
        if g is None:
            g = bpy.data.node_groups.new("glTF Material Output", "ShaderNodeTree")
            g.interface.new_socket("Occlusion", in_out="INPUT", socket_type="NodeSocketFloat")
            g.interface.new_socket("Thickness", in_out="INPUT", socket_type="NodeSocketFloat")
            g.nodes.new("NodeGroupOutput")
            g.nodes.new("NodeGroupInput")
        n = nt.nodes.new("ShaderNodeGroup")
        n.node_tree = g
        n.inputs["Thickness"].default_value = thickness
    return mat


def assign(obj, mat, smooth=False):
    obj.data.materials.clear()
    obj.data.materials.append(mat)
    if smooth:
        obj.data.shade_smooth()
    return obj


def active():
    return bpy.context.view_layer.objects.active


def sphere(name, loc, r, mat, seg=64):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=seg, ring_count=seg // 2, radius=r, location=loc)
    o = active()
    o.name = o.data.name = name
    return assign(o, mat, smooth=True)


def ico(name, loc, r, mat, sub=2):
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=sub, radius=r, location=loc)
    o = active()
    o.name = o.data.name = name
    return assign(o, mat, smooth=True)


def box(name, lo, hi, mat, rot_z=0.0):
    """An axis-aligned box from corner lo to corner hi (then turned about z)."""
    c = [(a + b) / 2 for a, b in zip(lo, hi)]
    bpy.ops.mesh.primitive_cube_add(size=1.0, location=c)
    o = active()
    o.name = o.data.name = name
    o.scale = [b - a for a, b in zip(lo, hi)]
    o.rotation_euler = (0.0, 0.0, math.radians(rot_z))
    return assign(o, mat)


def quads_mesh(name, quads, mat):
    """One mesh of quads (each 4 corners, counter-clockwise seen from the front)."""
    verts, faces = [], []
    for q in quads:
        faces.append(tuple(range(len(verts), len(verts) + 4)))
        verts.extend(q)
    me = bpy.data.meshes.new(name)
    me.from_pydata(verts, [], faces)
    me.update()
    o = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(o)
    return assign(o, mat)


def emissive_panel(name, centre, normal, w, h, radiance, colour, depth=0.02):
    """A softbox: a thin closed box whose face towards `normal` emits
    (front face only, in both renderers), the other faces black."""
    n = Vector(normal).normalized()
    u = n.cross(Vector((0, 0, 1)))
    if u.length < 1e-6:
        u = Vector((1, 0, 0))
    u.normalize()
    v = n.cross(u)  # u x v = n: the front face's corners below are counter-clockwise seen from +n
    c = Vector(centre)
    hw, hh = u * (w / 2), v * (h / 2)
    f = [c - hw - hh, c + hw - hh, c + hw + hh, c - hw + hh]  # ccw seen from +n
    b = [p - n * depth for p in f]
    black = material(name + " back", base=(0.0, 0.0, 0.0), roughness=1.0)
    emit = material(name, base=(0.0, 0.0, 0.0), roughness=1.0, emission=colour, strength=radiance)
    quads = [f, [b[0], b[3], b[2], b[1]]]
    for k in range(4):
        quads.append([f[k], b[k], b[(k + 1) % 4], f[(k + 1) % 4]])
    o = quads_mesh(name, quads, black)
    assert o.data.polygons[0].normal.dot(n) > 0.99
    o.data.materials.append(emit)
    o.data.polygons[0].material_index = 1
    return o


def point_light(name, loc, watts, colour=(1.0, 1.0, 1.0)):
    ld = bpy.data.lights.new(name, "POINT")
    ld.energy, ld.color = watts, colour
    ld.shadow_soft_size = 0.0
    ld.use_soft_falloff = False
    o = bpy.data.objects.new(name, ld)
    o.location = loc
    bpy.context.scene.collection.objects.link(o)
    return o


def sun_light(name, direction, strength, colour=(1.0, 1.0, 1.0)):
    """direction: where the light travels."""
    ld = bpy.data.lights.new(name, "SUN")
    ld.energy, ld.color, ld.angle = strength, colour, 0.0
    o = bpy.data.objects.new(name, ld)
    o.rotation_mode = "QUATERNION"
    o.rotation_quaternion = Vector(direction).normalized().to_track_quat("-Z", "Y")
    bpy.context.scene.collection.objects.link(o)
    return o


def camera(loc, target, lens, fstop, focus_obj, width, height):
    sc = bpy.context.scene
    cd = bpy.data.cameras.new("Camera")
    cd.lens, cd.sensor_width, cd.sensor_fit = lens, 36.0, "HORIZONTAL"
    cd.dof.use_dof = True
    cd.dof.aperture_fstop = fstop
    cd.dof.focus_object = focus_obj
    cd.clip_start = 0.01
    o = bpy.data.objects.new("Camera", cd)
    o.location = loc
    o.rotation_mode = "QUATERNION"
    o.rotation_quaternion = (Vector(target) - Vector(loc)).to_track_quat("-Z", "Y")
    sc.collection.objects.link(o)
    sc.camera = o
    sc.render.resolution_x, sc.render.resolution_y = width, height
    sc.render.resolution_percentage = 100
    return o


def suzanne(name, loc, size, mat, rot_z=0.0, tilt=0.0):
    bpy.ops.mesh.primitive_monkey_add(size=size, location=loc,
                                      rotation=(math.radians(tilt), 0.0, math.radians(rot_z)))
    o = active()
    o.name = o.data.name = name
    m = o.modifiers.new("Subdivision", "SUBSURF")
    m.levels = m.render_levels = 2
    return assign(o, mat, smooth=True)


def refract(d, n, eta):
    """d refracted at a surface of normal n (n . d < 0), eta = n_from / n_to."""
    ci = -d.dot(n)
    k = 1.0 - eta * eta * (1.0 - ci * ci)
    return (d * eta + n * (eta * ci - math.sqrt(k))).normalized()


def through_ball(eye, c, r, ior, y_far, z_far):
    """A point at y = y_far, height about z_far, that the eye sees through
    the glass ball (c, r): bisection on the height at which the eye's ray
    passes the ball's centre plane, tracing both refractions."""
    axis = (c - eye).normalized()
    up = axis.cross(Vector((0, 0, 1))).cross(axis).normalized()
    if up.z < 0:
        up = -up

    def far_point(h):
        d = ((c + up * h) - eye).normalized()
        oc = eye - c
        b = oc.dot(d)
        t1 = -b - math.sqrt(b * b - (oc.dot(oc) - r * r))
        p1 = eye + d * t1
        d1 = refract(d, (p1 - c).normalized(), 1.0 / ior)
        t2 = -2.0 * (p1 - c).dot(d1)  # the chord's far end
        p2 = p1 + d1 * t2
        d2 = refract(d1, -(p2 - c).normalized(), ior)
        return p2 + d2 * ((y_far - p2.y) / d2.y)

    lo, hi = -0.95 * r, 0.0  # rays below the centre leave upwards
    for _ in range(60):
        mid = (lo + hi) / 2
        if far_point(mid).z > z_far:
            lo = mid
        else:
            hi = mid
    return far_point((lo + hi) / 2)


def build_still_life():
    """720x480, 50 mm f/1.8 on Suzanne; beads 15 m behind; softbox; 60 W point."""
    floor = material("Floor", base=(0.45, 0.42, 0.38), roughness=0.6)
    quads_mesh("Floor", [[(-6, -4, 0), (6, -4, 0), (6, 24, 0), (-6, 24, 0)]], floor)
    suz = suzanne("Suzanne", (0.0, 0.1, 0.25), 0.4, material(
        "Clay", base=(0.7, 0.5, 0.35), roughness=0.85), rot_z=-10.0, tilt=-10.0)
    suz.location.z = 0.155  # chin on the floor
    sphere("Red plastic", (-0.48, 0.05, 0.16), 0.16,
           material("Red plastic", base=(0.8, 0.04, 0.03), roughness=0.2))
    sphere("Gold", (0.3, 0.45, 0.14), 0.14,
           material("Gold", base=(1.0, 0.766, 0.336), metallic=1.0, roughness=0.15))
    glass_c = Vector((0.42, -0.22, 0.13))
    sphere("Glass", glass_c, 0.13, material("Glass", base=(1, 1, 1), roughness=0.0,
                                            transmission=1.0, ior=1.45, thickness=0.26))
    bpy.ops.object.text_add(location=(-0.25, -0.42, 0.0), rotation=(math.radians(90), 0, 0))
    t = active()
    t.data.body = "dofray"
    t.data.size, t.data.extrude = 0.11, 0.012
    t.data.align_x = "CENTER"
    t.location.z = 0.025  # the descender of the y above the floor
    bpy.ops.object.convert(target="MESH")
    t = active()
    t.name = t.data.name = "Text"
    assign(t, material("Text", base=(0.85, 0.85, 0.8), roughness=0.4))
    cam_loc, target = Vector((0.0, -2.0, 0.42)), Vector((0.0, 0.1, 0.15))
    # Beads about 15 m behind the subjects; bead 0 on the line from the
    # camera through the glass ball's centre, so it is seen through it.
    b0 = through_ball(cam_loc, glass_c, 0.13, 1.45, glass_c.y + 15.0, 1.3)
    beads = [(b0, 15000.0, (1.0, 0.85, 0.6)),
             (Vector((-1.8, 15.2, 1.5)), 8000.0, (1.0, 0.7, 0.4)),
             (Vector((0.6, 15.5, 2.0)), 3000.0, (0.6, 0.8, 1.0)),
             (Vector((2.6, 14.8, 1.0)), 6000.0, (1.0, 0.9, 0.8))]
    for k, (p, s, col) in enumerate(beads):
        ico(f"Bead {k}", p, 0.04, material(f"Bead {k}", base=(0, 0, 0), roughness=1.0,
                                            emission=col, strength=s))
    emissive_panel("Softbox", (-1.3, -1.0, 1.5), (1.3, 1.1, -1.3), 0.9, 0.6, 12.0,
                   (1.0, 0.97, 0.92))
    point_light("Point 60 W", (1.3, -0.6, 1.6), 60.0)
    camera(cam_loc, target, 50.0, 1.8, suz, 720, 480)
    return dict(width=720, height=480, f_number=1.8, focus="Suzanne")


def build_indoor():
    """A room with a window (sun + sky quad), a table lamp, objects on a table."""
    wall = material("Wall", base=(0.75, 0.72, 0.66), roughness=0.9)
    X0, X1, Y0, Y1, H = -3.0, 3.0, -3.0, 3.0, 2.8
    wx0, wx1, wz0, wz1 = -2.0, -0.4, 0.8, 2.3  # the window in the wall y = Y1
    quads = [
        [(X0, Y0, H), (X1, Y0, H), (X1, Y1, H), (X0, Y1, H)][::-1],  # ceiling, facing down
        [(X0, Y0, 0), (X0, Y1, 0), (X0, Y1, H), (X0, Y0, H)][::-1],  # x = X0, facing +x
        [(X1, Y0, 0), (X1, Y1, 0), (X1, Y1, H), (X1, Y0, H)],  # x = X1, facing -x
        [(X0, Y0, 0), (X1, Y0, 0), (X1, Y0, H), (X0, Y0, H)][::-1],  # y = Y0, facing +y
    ]
    for a, b in (((X0, 0), (wx0, H)), ((wx1, 0), (X1, H)), ((wx0, 0), (wx1, wz0)),
                 ((wx0, wz1), (wx1, H))):  # y = Y1 around the window, facing -y
        quads.append([(a[0], Y1, a[1]), (b[0], Y1, a[1]), (b[0], Y1, b[1]), (a[0], Y1, b[1])])
    quads_mesh("Room", quads, wall)
    quads_mesh("Floor", [[(X0, Y0, 0), (X1, Y0, 0), (X1, Y1, 0), (X0, Y1, 0)]],
               material("Wood floor", base=(0.35, 0.2, 0.1), roughness=0.45))
    quads_mesh("Ground", [[(-9, Y1, -0.05), (7, Y1, -0.05), (7, 7.0, -0.05), (-9, 7.0, -0.05)]],
               material("Grass", base=(0.12, 0.2, 0.06), roughness=0.9))
    # Sky: the front face of a closed box 4 m outside, facing the window.
    emissive_panel("Sky", (-1.0, 7.0, 1.5), (0, -1, 0), 16.0, 7.0, 1.5, (0.55, 0.75, 1.0))
    el, az = math.radians(52.0), math.radians(20.0)
    sun_light("Sun", (math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), -math.sin(el)),
              4.0, (1.0, 0.93, 0.82))
    # Table: top at 0.75 m, four legs.
    wood = material("Table", base=(0.5, 0.32, 0.18), roughness=0.35)
    tx0, tx1, ty0, ty1 = -1.0, 0.5, 1.1, 2.0
    box("Table top", (tx0, ty0, 0.71), (tx1, ty1, 0.75), wood)
    for x, y in ((tx0 + 0.05, ty0 + 0.05), (tx1 - 0.05, ty0 + 0.05), (tx0 + 0.05, ty1 - 0.05),
                 (tx1 - 0.05, ty1 - 0.05)):
        box("Table leg", (x - 0.03, y - 0.03, 0.0), (x + 0.03, y + 0.03, 0.71), wood)
    bpy.ops.mesh.primitive_cylinder_add(vertices=48, radius=0.045, depth=0.1,
                                        location=(-0.15, 1.4, 0.80))
    mug = active()
    mug.name = mug.data.name = "Mug"
    assign(mug, material("Ceramic", base=(0.9, 0.88, 0.82), roughness=0.25), smooth=True)
    mug.data.set_sharp_from_angle(angle=math.radians(40.0))  # flat caps
    box("Book", (-0.75, 1.45, 0.75), (-0.52, 1.75, 0.785),
        material("Book", base=(0.1, 0.2, 0.5), roughness=0.6), rot_z=15.0)
    sphere("Apple", (0.05, 1.62, 0.795), 0.045, material("Apple", base=(0.6, 0.05, 0.03),
                                                          roughness=0.35), seg=32)
    sphere("Paperweight", (-0.38, 1.3, 0.79), 0.04, material(
        "Glass", base=(1, 1, 1), roughness=0.0, transmission=1.0, ior=1.5, thickness=0.08), seg=32)
    # Table lamp: base, pole, an open shade, a 15 W point light inside.
    lx, ly = 0.25, 1.8
    metal = material("Lamp metal", base=(0.6, 0.6, 0.6), metallic=1.0, roughness=0.3)
    bpy.ops.mesh.primitive_cylinder_add(vertices=32, radius=0.07, depth=0.02,
                                        location=(lx, ly, 0.76))
    assign(active(), metal).name = "Lamp base"
    bpy.ops.mesh.primitive_cylinder_add(vertices=16, radius=0.008, depth=0.28,
                                        location=(lx, ly, 0.91))  # its top below the bulb
    assign(active(), metal).name = "Lamp pole"
    bpy.ops.mesh.primitive_cone_add(vertices=48, radius1=0.15, radius2=0.09, depth=0.18,
                                    end_fill_type="NOTHING", location=(lx, ly, 1.12))
    assign(active(), material("Shade", base=(0.9, 0.85, 0.7), roughness=0.9), smooth=True)
    active().name = "Lamp shade"
    point_light("Lamp bulb", (lx, ly, 1.12), 15.0, (1.0, 0.8, 0.55))
    camera((0.2, -0.15, 1.15), (-0.03, 1.5, 0.93), 50.0, 2.0, mug, 720, 480)
    return dict(width=720, height=480, f_number=2.0, focus="Mug")


def build_lights_behind_glass():
    """40 tiny bright beads behind a glass pane, a mirror behind them, a diffuse subject."""
    quads_mesh("Floor", [[(-4, -4, 0), (4, -4, 0), (4, 6, 0), (-4, 6, 0)]],
               material("Floor", base=(0.12, 0.12, 0.13), roughness=0.35))
    box("Pedestal", (-0.16, -0.16, 0.0), (0.16, 0.16, 0.22),
        material("Pedestal", base=(0.5, 0.5, 0.5), roughness=0.7))
    suz = suzanne("Suzanne", (0.0, 0.0, 0.36), 0.3, material(
        "White clay", base=(0.8, 0.78, 0.75), roughness=1.0), rot_z=-15.0)
    glass = material("Glass", base=(1, 1, 1), roughness=0.0, transmission=1.0, ior=1.5,
                     thickness=0.015)
    box("Glass pane", (-1.1, 1.2, 0.0), (1.1, 1.215, 1.5), glass)
    sphere("Glass ball", (-0.38, 0.15, 0.09), 0.09, material(
        "Glass ball", base=(1, 1, 1), roughness=0.0, transmission=1.0, ior=1.5, thickness=0.18))
    # The mirror: a thin box 1 m behind the beads, facing the camera, turned
    # 8 degrees, so that the beads are also seen reflected, through the pane.
    mirror = material("Mirror", base=(0.92, 0.92, 0.92), metallic=1.0, roughness=0.0)
    box("Mirror", (-1.6, -0.01, 0.0), (1.6, 0.01, 1.6), mirror,
        rot_z=8.0).location = (0.0, 3.0, 0.95)
    cols = [(1.0, 0.8, 0.5), (1.0, 0.6, 0.3), (1.0, 0.9, 0.75), (0.7, 0.8, 1.0)]
    n = 40
    for k in range(n):
        x = -1.6 + 3.2 * k / (n - 1)
        z = 0.55 + 0.25 * (math.cosh(x / 1.1) - 1.0)
        y = 2.0 + 0.15 * math.sin(2.1 * k)
        s = (2000.0, 3500.0, 6000.0)[k % 3]
        ico(f"Fairy {k}", (x, y, z), 0.008, material(f"Fairy {k}", base=(0, 0, 0), roughness=1.0,
                                                     emission=cols[k % 4], strength=s), sub=2)
    point_light("Key 60 W", (-0.9, -1.0, 1.3), 60.0, (1.0, 0.95, 0.9))
    camera((0.05, -1.7, 0.5), (0.0, 0.0, 0.36), 50.0, 1.4, suz, 720, 480)
    return dict(width=720, height=480, f_number=1.4, focus="Suzanne")


SCENES = {"still_life": build_still_life, "indoor": build_indoor,
          "lights_behind_glass": build_lights_behind_glass}


def only_lights(keep):
    """Deletes the lights, and turns off the emission of the meshes, whose
    names contain none of the strings of keep; returns what is left on."""
    left = []
    for o in list(bpy.context.scene.objects):
        hit = any(k in o.name for k in keep)
        if o.type == "LIGHT":
            if hit:
                left.append(o.name)
            else:
                bpy.data.objects.remove(o)
        elif o.type == "MESH":
            for m in o.data.materials:
                b = m.node_tree.nodes.get("Principled BSDF")
                if b and b.inputs["Emission Strength"].default_value > 0:
                    if hit:
                        left.append(o.name)
                    else:
                        b.inputs["Emission Strength"].default_value = 0.0
    return left


def build(name, out, stem, keep):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    world = bpy.data.worlds.new("Black")
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0, 0, 0, 1)
    sc.world = world
    meta = SCENES[name]()
    if keep:
        print(f"{stem}: lights and emitters left on: {', '.join(only_lights(keep))}")
    blend, glb = os.path.join(out, stem + ".blend"), os.path.join(out, stem + ".glb")
    bpy.context.preferences.filepaths.save_version = 0  # no NAME.blend1 backups
    bpy.ops.wm.save_as_mainfile(filepath=blend, compress=True)
    log = io.StringIO()
    with contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        bpy.ops.export_scene.gltf(
            filepath=glb, export_format="GLB", export_yup=True, export_apply=True,
            export_cameras=True, export_lights=True,
            export_import_convert_lighting_mode="SPEC", export_materials="EXPORT")
    for line in log.getvalue().splitlines():  # the exporter's warnings and errors
        if "WARNING" in line or "ERROR" in line:
            print("  glTF exporter:", line)
    meta["tris"] = sum(len(o.data.polygons) for o in sc.objects if o.type == "MESH")
    print(f"{stem}: {blend}, {glb} ({os.path.getsize(glb) / 1e6:.2f} MB)")
    return meta


# ---------------------------------------------------------------- rendering

def setup_cycles(scene, width, height, bounces, threads):
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = width, height, 100
    r.film_transparent = False
    r.use_compositing = r.use_sequencer = False
    r.threads_mode, r.threads = "FIXED", threads
    c = scene.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.use_animated_seed = False
    c.pixel_filter_type, c.filter_width = "BOX", 1.0
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.light_sampling_threshold = 0.0
    c.caustics_reflective = c.caustics_refractive = True
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = bounces
    c.transmission_bounces = c.volume_bounces = c.transparent_max_bounces = bounces
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
    im = r.image_settings
    im.file_format, im.color_depth, im.color_mode, im.exr_codec = "OPEN_EXR", "32", "RGB", "ZIP"


def render_cycles(blend, path, spp, seed, args, width, height):
    """One Cycles render of the .blend to path; returns (render s, wall s)."""
    bpy.ops.wm.open_mainfile(filepath=blend)
    scene = bpy.context.scene
    setup_cycles(scene, width, height, args.bounces, args.threads)
    scene.cycles.samples, scene.cycles.seed = spp, seed
    first = []

    def stats(s, *_):
        if not first and "Sample" in str(s):
            first.append(time.time())

    bpy.app.handlers.render_stats.append(stats)
    t0 = time.time()
    bpy.ops.render.render()
    t1 = time.time()
    bpy.app.handlers.render_stats.remove(stats)
    bpy.data.images["Render Result"].save_render(filepath=path, scene=scene)
    return (t1 - first[0] if first else t1 - t0), t1 - t0


def dofray_toml(path, glb, meta, width, height, bounces):
    with open(path, "w") as f:
        f.write(f"""# Written by tools/compare/cycles_error.py
[film]
width = {width}
height = {height}
filter = "box"

[render]
spp = 16
max_depth = {bounces + 2}
seed = {SEED}

[camera]
from_gltf = "Camera"

[camera.lens]
f_number = {meta['f_number']}
focus_on = {{ name = "{meta['focus']}", point = "origin" }}

[[shapes]]
type = "gltf"
file = "{os.path.relpath(glb, os.path.dirname(path))}"
""")


def render_dofray(args, toml, path, spp, seed, extra):
    cmd = [args.dofray, "render", toml, "-o", path, "--aov", "", "--spp", str(spp),
           "--seed", str(seed), "--threads", str(args.threads)] + shlex.split(extra)
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.time() - t0
    if p.returncode != 0:
        sys.exit(f"dofray failed ({p.returncode}): {' '.join(cmd)}\n{p.stdout}{p.stderr}")
    m = re.search(r"in ([0-9.]+) s render \+ ([0-9.]+) s load", p.stdout + p.stderr)
    notes = [l for l in (p.stdout + p.stderr).splitlines() if l.strip() and not l.startswith("wrote")]
    return (float(m.group(1)) if m else wall), wall, notes


# ---------------------------------------------------------------- metrics

def load_exr(path):
    """RGB of a linear EXR, (height, width, 3), top row first."""
    img = bpy.data.images.load(path)
    img.colorspace_settings.name = "Non-Color"
    w, h = img.size
    px = np.empty(w * h * img.channels, dtype=np.float32)
    img.pixels.foreach_get(px)
    ch = img.channels
    bpy.data.images.remove(img)
    return px.reshape(h, w, ch)[::-1, :, :3].astype(np.float64)


def rel_mse(x, ref):
    return float(np.mean((x - ref) ** 2 / (ref ** 2 + EPS)))


def blocks(img, k=BLOCK):
    h, w = img.shape[0] // k * k, img.shape[1] // k * k
    return img[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def write_preview(path, imgs):
    """Side by side, clipped, sRGB, 8-bit PNG."""
    row = np.concatenate(imgs, axis=1)
    c = np.clip(row, 0, 1)
    c = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    h, w = c.shape[:2]
    rgba = np.ones((h, w, 4), dtype=np.float32)
    rgba[:, :, :3] = c[::-1]
    img = bpy.data.images.new("preview", w, h, alpha=False)
    img.colorspace_settings.name = "Non-Color"
    img.pixels.foreach_set(rgba.ravel())
    img.filepath_raw, img.file_format = path, "PNG"
    img.save()
    bpy.data.images.remove(img)


def box_filter(img, r=SMOOTH):
    """Mean over the (2r+1)^2 neighbourhood (edges: the pixels inside)."""
    h, w = img.shape[:2]
    c = np.pad(img, ((1, 0), (1, 0), (0, 0))).cumsum(0).cumsum(1)
    y0, y1 = np.clip(np.arange(h) - r, 0, h), np.clip(np.arange(h) + r + 1, 0, h)
    x0, x1 = np.clip(np.arange(w) - r, 0, w), np.clip(np.arange(w) + r + 1, 0, w)
    s = c[y1][:, x1] - c[y0][:, x1] - c[y1][:, x0] + c[y0][:, x0]
    return s / ((y1 - y0)[:, None, None] * (x1 - x0)[None, :, None])


def rel_err(x, ref, den):
    """Per-pixel relMSE (mean over channels) of x against ref, denominator den^2 + EPS."""
    return ((x - ref) ** 2 / (den ** 2 + EPS)).mean(axis=2)


def trimmed(e, frac=None):
    """Mean of a per-pixel error map without its largest frac (TRIM) of pixels."""
    v = np.sort(e.ravel())
    return float(v[:v.size - int(v.size * (TRIM if frac is None else frac))].mean())


def write_errmaps(path, maps):
    """Per-pixel relMSE maps side by side, log10 from -4 (black) to +2 (white)."""
    v = np.clip((np.log10(np.concatenate(maps, axis=1) + 1e-12) + 4) / 6, 0, 1)
    write_preview(path, [np.repeat(v[:, :, None], 3, axis=2) ** 2.2])


def report(args, d, times, tag, rtag):
    """The tables of one scene from the images in d."""
    half = args.ref_spp // 2
    names = {"Cycles": ("cycles", "", ""), "dofray": ("dofray", rtag, tag)}
    refs, halves, renders = {}, {}, {}
    for rend, (pre, rt, t_) in names.items():
        ra, rb = (os.path.join(d, f"{pre}_ref{args.ref_spp}{k}{rt}.exr") for k in "ab")
        if not (os.path.exists(ra) and os.path.exists(rb)):
            print(f"  ({rend}: no reference in {d})")
            continue
        halves[rend] = load_exr(ra), load_exr(rb)
        refs[rend] = (halves[rend][0] + halves[rend][1]) / 2
        for s in args.spp:
            f = os.path.join(d, f"{pre}_{s}{t_}.exr")
            if os.path.exists(f):
                renders[(rend, s)] = (load_exr(f), times.get(os.path.basename(f), {}))
    if not refs:
        return
    # The smoothed denominator: both references (they should agree), box-filtered.
    den = box_filter(sum(refs.values()) / len(refs))
    bden = blocks(den)
    rows, refrow = {}, {}
    for rend, (a, b) in halves.items():
        ref = refs[rend]
        refrow[rend] = dict(
            noise=rel_mse(a, b) / 4, bnoise=rel_mse(blocks(a), blocks(b)) / 4,
            noise_s=float(rel_err(a, b, den).mean()) / 4,
            bnoise_s=float(rel_err(blocks(a), blocks(b), bden).mean()) / 4,
            tnoise_s=trimmed(rel_err(a, b, den)) / 4,
            t=sum(times.get(f"{names[rend][0]}_ref{args.ref_spp}{k}{names[rend][1]}.exr",
                            {}).get("render", float("nan")) for k in "ab"))
    for (rend, s), (x, tm) in renders.items():
        ref, rr = refs[rend], refrow[rend]
        e = rel_err(x, ref, ref)
        es = rel_err(x, ref, den)
        top = np.sort(e.ravel())[::-1]
        bright = (den @ LUMA) > BRIGHT
        rows[(rend, s)] = dict(
            rel=float(e.mean()), block=rel_mse(blocks(x), blocks(ref)),
            top=float(top[:max(1, top.size // 1000)].sum() / max(top.sum(), 1e-30)),
            net=float(es.mean()) - rr["noise_s"],
            bnet=float(rel_err(blocks(x), blocks(ref), bden).mean()) - rr["bnoise_s"],
            share=float(es[bright].sum() / max(es.sum(), 1e-30)),
            trim=trimmed(es) - rr["tnoise_s"],
            bright=float((x @ LUMA).max()), mean=float((x @ LUMA).mean()),
            t=tm.get("render", float("nan")), wall=tm.get("wall", float("nan")))
        rows[(rend, s)]["es"] = es
    print(f"\n| renderer | spp | relMSE | block relMSE | worst 0.1% px share | "
          f"net relMSE* | block net* | trimmed net* | share Y*>{BRIGHT:g} | brightest | mean Y | "
          f"time s | wall s | net* x time |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for (rend, s), r in sorted(rows.items()):
        print(f"| {rend} | {s} | {r['rel']:.4g} | {r['block']:.4g} | {r['top']:.2f} | "
              f"{r['net']:.4g} | {r['bnet']:.4g} | {r['trim']:.4g} | {r['share']:.2f} | "
              f"{r['bright']:.4g} | "
              f"{r['mean']:.4g} | {r['t']:.2f} | {r['wall']:.2f} | {r['net'] * r['t']:.4g} |")
    for rend, rr in refrow.items():
        y = refs[rend] @ LUMA
        print(f"| {rend} ref | {args.ref_spp} | ref noise {rr['noise']:.3g} | "
              f"{rr['bnoise']:.3g} | | ref noise* {rr['noise_s']:.3g} | {rr['bnoise_s']:.3g} | "
              f"{rr['tnoise_s']:.3g} | | {y.max():.4g} | {y.mean():.4g} | {rr['t']:.1f} | | |")
    frac = float(((den @ LUMA) > BRIGHT).mean())
    print(f"(* = against the own reference, denominator the {2 * SMOOTH + 1}x{2 * SMOOTH + 1} "
          f"box-filtered mean of the references, net = minus the reference's own noise "
          f"relMSE(A, B)/4; trimmed: without the {TRIM * 100:g} % of pixels of largest "
          f"error; share: of net* error in the {frac * 100:.2f} % of pixels whose "
          f"filtered reference luminance Y* > {BRIGHT:g})")
    if len(refs) == 2:
        yc, yd = refs["Cycles"] @ LUMA, refs["dofray"] @ LUMA
        mc, md = refs["Cycles"].mean(axis=(0, 1)), refs["dofray"].mean(axis=(0, 1))
        lo = (den @ LUMA) <= BRIGHT
        print(f"\nreference means, Cycles | dofray | dofray/Cycles - 1: luminance "
              f"{yc.mean():.4f} | {yd.mean():.4f} | {(yd.mean() / yc.mean() - 1) * 100:+.1f} %; "
              f"pixels with Y* <= {BRIGHT:g}: {yc[lo].mean():.4f} | {yd[lo].mean():.4f} | "
              f"{(yd[lo].mean() / yc[lo].mean() - 1) * 100:+.1f} %; median "
              f"{np.median(yc):.4f} | {np.median(yd):.4f}; RGB "
              f"{' '.join(f'{v:.4f}' for v in mc)} | {' '.join(f'{v:.4f}' for v in md)}; "
              f"block relMSE(dofray ref, Cycles ref) "
              f"{rel_mse(blocks(refs['dofray']), blocks(refs['Cycles'])):.4g}")
        write_preview(os.path.join(d, "preview_ref.png"), [refs["Cycles"], refs["dofray"]])
    ratios = []
    for s in args.spp:
        c, f = rows.get(("Cycles", s)), rows.get(("dofray", s))
        if c and f:
            write_errmaps(os.path.join(d, f"errmap_{s}{tag}.png"), [c["es"], f["es"]])
            ratios.append((s, f["rel"] / c["rel"], f["net"] / c["net"], f["bnet"] / c["bnet"],
                           f["trim"] / c["trim"], f["t"] / c["t"],
                           f["net"] * f["t"] / (c["net"] * c["t"]),
                           f["trim"] * f["t"] / (c["trim"] * c["t"])))
    if ratios:
        print("\n| spp | dofray/Cycles relMSE | net* relMSE per sample | block net* | "
              "trimmed net* | time ratio | time to equal error (net* x time) | (trimmed) |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|")
        for s, r0, r, b, tr, t, tt, ttr in ratios:
            print(f"| {s} | {r0:.3g} | {r:.3g} | {b:.3g} | {tr:.3g} | {t:.3g} | {tt:.3g} | "
                  f"{ttr:.3g} |")


def main():
    args = parse_args()
    os.makedirs(args.out, exist_ok=True)
    tag = ("_" + hashlib.sha1(args.dofray_args.encode()).hexdigest()[:6]) if args.dofray_args else ""
    rtag = (("_" + hashlib.sha1(args.dofray_ref_args.encode()).hexdigest()[:6])
            if args.dofray_ref_args else "")
    half = args.ref_spp // 2
    commit = subprocess.run(["git", "-C", ROOT, "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True).stdout.strip()
    load = os.getloadavg()
    print(f"# cycles_error.py: bpy {bpy.app.version_string}, dofray {args.dofray} "
          f"(repo HEAD {commit}), threads {args.threads}, load {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f}, dofray args '{args.dofray_args}', ref args '{args.dofray_ref_args}'")
    for name in args.scenes:
        stem = name + ("-only-" + "+".join(args.only_lights) if args.only_lights else "")
        meta = build(name, args.out, stem, args.only_lights)
        blend, glb = os.path.join(args.out, stem + ".blend"), os.path.join(args.out, stem + ".glb")
        w, h = max(1, round(meta["width"] * args.scale)), max(1, round(meta["height"] * args.scale))
        d = os.path.join(args.out, stem, f"s{args.scale:g}")
        os.makedirs(d, exist_ok=True)
        tpath = os.path.join(d, "times.json")
        times = json.load(open(tpath)) if os.path.exists(tpath) else {}
        toml = os.path.join(d, "dofray.toml")
        dofray_toml(toml, glb, meta, w, h, args.bounces)
        print(f"\n## {stem}: {w}x{h}, {meta['tris']} polygons, f/{meta['f_number']} "
              f"on {meta['focus']}, Cycles {args.bounces} bounces = dofray max_depth "
              f"{args.bounces + 2}; load {os.getloadavg()[0]:.2f}")
        jobs = []  # (renderer, label, file, spp, seed, extra)
        for s in args.spp:
            jobs.append(("Cycles", s, f"cycles_{s}.exr", s, SEED, None))
            jobs.append(("dofray", s, f"dofray_{s}{tag}.exr", s, SEED, args.dofray_args))
        for k, seed in zip("ab", REF_SEEDS):
            jobs.append(("Cycles", f"ref{k}", f"cycles_ref{args.ref_spp}{k}.exr", half, seed, None))
            jobs.append(("dofray", f"ref{k}", f"dofray_ref{args.ref_spp}{k}{rtag}.exr", half, seed,
                         args.dofray_ref_args))
        notes_shown = False
        for rend, label, fname, spp, seed, extra in jobs:
            path = os.path.join(d, fname)
            if (rend == "Cycles" and args.skip_cycles) or (rend == "dofray" and args.skip_dofray):
                continue
            if args.reuse and os.path.exists(path) and fname in times:
                continue
            if rend == "Cycles":
                t, wall = render_cycles(blend, path, spp, seed, args, w, h)
                notes = []
            else:
                t, wall, notes = render_dofray(args, toml, path, spp, seed, extra)
                if notes and not notes_shown:
                    print("dofray says:\n  " + "\n  ".join(notes))
                    notes_shown = True
            times[fname] = {"render": t, "wall": wall, "load": os.getloadavg()[0]}
            json.dump(times, open(tpath, "w"), indent=1)
            print(f"  {rend} {label} ({spp} spp): {t:.1f} s render, {wall:.1f} s wall, "
                  f"load {os.getloadavg()[0]:.2f}", flush=True)
        report(args, d, times, tag, rtag)
    print(f"\nload at the end {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


main()
