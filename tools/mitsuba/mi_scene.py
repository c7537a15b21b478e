#!/usr/bin/env python3
"""Render a penumbra scene TOML with Mitsuba 3, matching penumbra's

    penumbra render SCENE --model physical --light area --ks-all 0 --max-depth 0

(physical model, direct light from the area lights only, every material diffuse).

Conventions taken from penumbra (README "Scene files", "Light transport", core/src/scene,
core/src/render/camera.rs, core/src/shading.rs, core/src/integrator/path.rs):

* geometry: `[[triangles]]` (world space) and `[[meshes]]` (model files: points scaled, rotated
  about x, then y, then z, then translated: p' = Rz Ry Rx (s p) + t); flat shading (face
  normals; Mitsuba would otherwise compute smooth vertex normals for PLY/OBJ without normals);
  shading is two-sided (penumbra flips the normal toward the ray), hence `twosided` BSDFs.
* physical model with ks = 0 and ambient 0: L = albedo / pi * E (E = irradiance from the area
  lights), i.e. a Lambertian `diffuse` BSDF with reflectance = albedo (linear RGB).
* area lights: emit on the side of the geometric normal (v1 - v0) x (v2 - v0) -- the same as
  Mitsuba's face normal -- with radiance = color * radiance; one-sided; a camera ray hitting the
  front side returns that radiance, the back side is black (a black BSDF on the light mesh).
  Light triangles are occluders as in penumbra.
* point lights are off (penumbra's `--light area`).
* camera: pinhole at `eye` looking at `look_at`, `up`, vertical field of view `vfov_deg`, the
  image's row 0 at the top; pixel samples uniform over the pixel (box filter of radius 0.5).
* integrator: `direct` with one emitter sample and no BSDF sample (light sampling only, the
  estimator of the same expectation as penumbra's direct term), emitters visible to the camera.

Usage:
    python3 mi_scene.py SCENE.toml --spp N --sampler ldsampler --width W --height H \
        --out out.exr [--threads 2] [--repeat 3] [--compare REF.exr] [--variant llvm_ad_rgb]
        [--max-depth M]     # Mitsuba's `path` (global illumination) in place of `direct`
"""

import argparse
import math
import os
import statistics
import sys
import time
import tomllib

# The LLVM backend needs libLLVM; set it before Dr.Jit is imported.
os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM.so.19.1")

import numpy as np  # noqa: E402

LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709, as penumbra's color::luminance
DEFAULT_ALBEDO = 0.7  # penumbra's albedo for a model file's faces without a material


# ---------------------------------------------------------------------------------------------
# The penumbra scene
# ---------------------------------------------------------------------------------------------

def rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def mesh_to_world(spec):
    """The 4x4 matrix of penumbra's MeshSpec::to_world: Rz Ry Rx (scale p) + translate."""
    scale = float(spec.get("scale", 1.0))
    rx, ry, rz = (math.radians(float(a)) for a in spec.get("rotate_deg", [0.0, 0.0, 0.0]))
    t = np.array(spec.get("translate", [0.0, 0.0, 0.0]), dtype=np.float64)
    m = np.eye(4)
    m[:3, :3] = rot_z(rz) @ rot_y(ry) @ rot_x(rx) * scale
    m[:3, 3] = t
    return m


def load_scene(path):
    with open(path, "rb") as f:
        return tomllib.load(f)


# ---------------------------------------------------------------------------------------------
# The Mitsuba scene
# ---------------------------------------------------------------------------------------------

def rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def diffuse(albedo):
    # Two-sided: penumbra shades both sides of every surface alike.
    return {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": rgb(albedo)}}


def make_mesh(mi, name, tris, bsdf, emitter=None):
    """A Mitsuba mesh from an (n, 3, 3) array of triangles (vertices not shared)."""
    tris = np.asarray(tris, dtype=np.float64).reshape(-1, 3, 3)
    n = tris.shape[0]
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf)
    if emitter is not None:
        props["emitter"] = mi.load_dict(emitter)
    mesh = mi.Mesh(name, 3 * n, n, props=props, has_vertex_normals=False)
    params = mi.traverse(mesh)
    pos_t = type(params["vertex_positions"])
    face_t = type(params["faces"])
    params["vertex_positions"] = pos_t(tris.reshape(-1).astype(np.float32))
    params["faces"] = face_t(np.arange(3 * n, dtype=np.uint32))
    params.update()
    return mesh


def build_scene(mi, scene_path, spp, sampler, width, height, max_depth=None):
    sc = load_scene(scene_path)
    scene_dir = os.path.dirname(os.path.abspath(scene_path))
    materials = {k: v for k, v in sc.get("materials", {}).items()}
    cam = sc["camera"]
    width = width or int(cam["width"])
    height = height or int(cam["height"])

    d = {"type": "scene"}
    if max_depth is None:
        d["integrator"] = {
            "type": "direct",
            "emitter_samples": 1,
            "bsdf_samples": 0,
            "hide_emitters": False,
        }
    else:
        # Global illumination: penumbra's `--gi path --max-depth D` is Mitsuba's `path` with
        # max_depth = D + 2 (README, Global illumination); Mitsuba's own Russian roulette.
        d["integrator"] = {"type": "path", "max_depth": max_depth, "hide_emitters": False}
    up = cam.get("up", [0.0, 1.0, 0.0])
    d["sensor"] = {
        "type": "perspective",
        "fov": float(cam["vfov_deg"]),
        "fov_axis": "y",
        "near_clip": 1e-3,
        "far_clip": 1e5,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=[float(x) for x in cam["eye"]],
            target=[float(x) for x in cam["look_at"]],
            up=[float(x) for x in up],
        ),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": {"type": sampler, "sample_count": spp},
    }

    # Room triangles: one mesh per material.
    by_mat = {}
    for t in sc.get("triangles", []):
        by_mat.setdefault(t["material"], []).append(t["v"])
    for mname, tris in by_mat.items():
        if mname not in materials:
            raise SystemExit(f"{scene_path}: unknown material {mname!r}")
        d[f"tris_{mname}"] = make_mesh(mi, f"tris_{mname}", tris,
                                       diffuse(materials[mname]["albedo"]))

    # Model files.
    for k, m in enumerate(sc.get("meshes", [])):
        f = m["file"]
        fpath = f if os.path.isabs(f) else os.path.join(scene_dir, f)
        ext = os.path.splitext(f)[1].lower()
        if "material" in m:
            albedo = materials[m["material"]]["albedo"]
        else:
            # penumbra names the faces' material FILE:default (albedo 0.7); a scene material of
            # that name sets it.
            dname = f"{os.path.basename(f)}:default"
            albedo = materials.get(dname, {}).get("albedo", [DEFAULT_ALBEDO] * 3)
            if ext == ".obj":
                with open(fpath, "r", errors="replace") as fh:
                    if any(line.startswith("usemtl") for line in fh):
                        raise SystemExit(f"{f}: OBJ materials (usemtl) are not supported; "
                                         "give the mesh a scene material")
        if ext == ".ply":
            plugin = "ply"
        elif ext == ".obj":
            plugin = "obj"
        else:
            raise SystemExit(f"{f}: only PLY and OBJ model files are supported here")
        d[f"mesh_{k}"] = {
            "type": plugin,
            "filename": fpath,
            "face_normals": True,  # flat shading, as penumbra
            "to_world": mi.ScalarTransform4f(mesh_to_world(m).tolist()),
            "bsdf": diffuse(albedo),
        }

    # Area lights: one-sided emitters on the normal's side, radiance = color x radiance, black.
    lights = sc.get("area_lights", [])
    if not lights:
        print("warning: the scene has no area lights: the image is black", file=sys.stderr)
    for k, l in enumerate(lights):
        color = np.array(l.get("color", [1.0, 1.0, 1.0]), dtype=np.float64)
        radiance = color * float(l.get("radiance", 1.0))
        d[f"light_{k}"] = make_mesh(
            mi, f"light_{k}", l["triangles"],
            {"type": "diffuse", "reflectance": rgb([0.0, 0.0, 0.0])},
            {"type": "area", "radiance": rgb(radiance)},
        )
    return mi.load_dict(d), (width, height)


# ---------------------------------------------------------------------------------------------
# Images
# ---------------------------------------------------------------------------------------------

def read_exr(mi, path):
    bmp = mi.Bitmap(path)
    a = np.array(bmp, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None].repeat(3, axis=2)
    return a[:, :, :3]


def compare(img, ref, blocks=4):
    """penumbra compare's rel_rmse on Rec. 709 luminance, plus mean ratios."""
    if img.shape != ref.shape:
        raise SystemExit(f"image sizes differ: {img.shape} vs {ref.shape}")
    la = img @ LUMA
    lb = ref @ LUMA
    rmse = float(np.sqrt(np.mean((la - lb) ** 2)))
    mean_ref = float(lb.mean())
    out = {
        "rmse": rmse,
        "rel_rmse": rmse / mean_ref,
        "mean_ratio": float(la.mean() / mean_ref),
        "channel_ratio": (img.reshape(-1, 3).mean(0) / ref.reshape(-1, 3).mean(0)).tolist(),
    }
    h, w = la.shape
    grid = np.zeros((blocks, blocks))
    for j in range(blocks):
        for i in range(blocks):
            ys = slice(j * h // blocks, (j + 1) * h // blocks)
            xs = slice(i * w // blocks, (i + 1) * w // blocks)
            sb = lb[ys, xs].sum()
            grid[j, i] = la[ys, xs].sum() / sb if sb > 0 else float("nan")
    out["block_ratio"] = grid
    return out


# ---------------------------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene")
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--sampler", default="ldsampler",
                    help="independent, stratified, multijitter, orthogonal, ldsampler")
    ap.add_argument("--width", type=int, default=0, help="image width (the scene camera's)")
    ap.add_argument("--height", type=int, default=0, help="image height (the scene camera's)")
    ap.add_argument("--out", default=None, help="output EXR")
    ap.add_argument("--threads", type=int, default=0, help="worker threads (0: Dr.Jit's default)")
    ap.add_argument("--repeat", type=int, default=3, help="timed renders after the warm-up")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("--max-depth", type=int, default=None,
                    help="render with Mitsuba's `path` integrator of this max_depth (penumbra's "
                         "`--gi path --max-depth D` is D + 2) instead of `direct`")
    ap.add_argument("--compare", default=None, metavar="REF.exr",
                    help="print rel_rmse (luminance RMSE / mean of REF), as penumbra compare")
    args = ap.parse_args()

    import drjit as dr
    import mitsuba as mi
    mi.set_variant(args.variant)
    if args.threads > 0:
        dr.set_thread_count(args.threads)

    t0 = time.perf_counter()
    scene, (w, h) = build_scene(mi, args.scene, args.spp, args.sampler, args.width, args.height,
                                args.max_depth)
    t_load = time.perf_counter() - t0
    sensor = scene.sensors()[0]
    real_spp = sensor.sampler().sample_count()
    nshapes = len(scene.shapes())
    print(f"scene: {args.scene}, {nshapes} shapes; loaded in {t_load:.2f} s; "
          f"{w}x{h}, {args.sampler} {real_spp} spp (asked {args.spp}), variant {args.variant}, "
          f"threads {dr.thread_count()}")

    def render():
        t = time.perf_counter()
        img = mi.render(scene, spp=real_spp, seed=args.seed)
        dr.eval(img)
        dr.sync_thread()
        return img, time.perf_counter() - t

    img, t_warm = render()
    print(f"warm-up render (kernel compilation): {t_warm:.3f} s")
    times = []
    for _ in range(max(args.repeat, 0)):
        img, t = render()
        times.append(t)
    if times:
        print("render times: " + ", ".join(f"{t:.3f}" for t in times) + " s")
        print(f"median render wall time: {statistics.median(times):.3f} s")

    arr = np.array(img, dtype=np.float64)[:, :, :3]
    # Mitsuba's EXR reader and writer (OpenEXR) wait on tasks of the Dr.Jit pool and deadlock
    # when that pool has a single thread: give it a second one for the file I/O (the timed
    # renders are done).
    if dr.thread_count() < 2:
        dr.set_thread_count(2)
    if args.out:
        bmp = mi.Bitmap(np.ascontiguousarray(arr.astype(np.float32)),
                        pixel_format=mi.Bitmap.PixelFormat.RGB)
        bmp.write(args.out)
        print(f"wrote {args.out}")
    if args.compare:
        ref = read_exr(mi, args.compare)
        c = compare(arr, ref)
        print(f"rmse {c['rmse']:.6g}")
        print(f"rel_rmse {c['rel_rmse']:.6g}")
        print(f"mean_ratio {c['mean_ratio']:.6f} (luminance, image / reference)")
        print("channel_ratio " + " ".join(f"{x:.6f}" for x in c["channel_ratio"]))
        print("block ratios (4x4, row 0 at the top):")
        for row in c["block_ratio"]:
            print("  " + " ".join(f"{x:8.5f}" for x in row))


if __name__ == "__main__":
    main()
