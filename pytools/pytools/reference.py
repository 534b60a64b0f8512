"""References for the renderer's TOML scenes.

brute force: per-pixel analytic ray casting of spheres and planes (and glTF triangles),
  shading by the renderer's formula
    (1 − r)·(ambient ⊗ c_amb + Σ_lights Phong + diffuse ⊗ E(n)/π) + r·L_env(reflect(I, n)),
  with E(n) the exact brute-force cosine convolution of the probe for every pixel's normal,
  L_env a probe lookup, and the probe in the background.
mitsuba: the same scene exported to Mitsuba 3 and path traced (CPU).
Both write an EXR with channels R, G, B (linear radiance) and `mask` (fraction of the pixel's
samples that hit an object; the brute-force geometry is used for both).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import cli, gltf_textures
from . import io as pio
from .io import ToolError
from .layouts import normalize
from .prefilter import irradiance_bruteforce, irradiance_cube, phong_lobe_bruteforce
from .probe import Probe
from .scene import Mesh, Scene, load_scene, plane_axes, write_ply

# --------------------------------------------------------------------------------------------
# ray casting
# --------------------------------------------------------------------------------------------

MAX_BRUTE_TRIANGLES = 200_000


def _hit_sphere(o, d, c, r):
    oc = o - c
    b = d @ oc
    cc = oc @ oc - r * r
    disc = b * b - cc
    sq = np.sqrt(np.maximum(disc, 0))
    t0 = -b - sq
    t1 = -b + sq
    t = np.where(t0 > 1e-6, t0, t1)
    ok = (disc >= 0) & (t > 1e-6)
    return np.where(ok, t, np.inf)


def _hit_plane(o, d, c, n, size):
    den = d @ n
    t = ((c - o) @ n) / np.where(np.abs(den) > 1e-12, den, np.nan)
    p = o + t[..., None] * d
    t1, t2 = plane_axes(n)
    q = p - c
    inside = (np.abs(q @ t1) <= size / 2) & (np.abs(q @ t2) <= size / 2)
    ok = np.isfinite(t) & (t > 1e-6) & inside
    return np.where(ok, t, np.inf)


def _clusters(P, F, leaf: int = 256) -> list:
    """Triangle index arrays of spatially compact clusters (recursive median split of the
    centroids along the longest axis, at most `leaf` triangles each)."""
    cen = P[F].mean(axis=1)
    out, todo = [], [np.arange(len(F))]
    while todo:
        idx = todo.pop()
        if len(idx) <= leaf:
            out.append(idx)
            continue
        c = cen[idx]
        ax = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        order = idx[np.argsort(c[:, ax], kind="stable")]
        todo += [order[:len(order) // 2], order[len(order) // 2:]]
    return out


def _hit_mesh(o, d, mesh: Mesh, chunk_tris=64, chunk_rays=2048):
    """Möller–Trumbore (chunked) -> t, triangle index, barycentrics. Exact: the triangles are
    grouped into spatially compact clusters and each cluster is tested only against the rays
    that hit its bounding sphere."""
    nr = len(d)
    tbest = np.full(nr, np.inf)
    tri = np.full(nr, -1, np.int64)
    bu = np.zeros(nr)
    bv = np.zeros(nr)
    P = mesh.positions
    F = mesh.faces

    def in_sphere(V, rays):   # the rays (indices) that hit or start inside V's bounding sphere
        cen = V.mean(axis=0)
        rad = np.linalg.norm(V - cen, axis=1).max() * 1.0001 + 1e-9
        if np.linalg.norm(o - cen) <= rad:
            return rays
        return rays[np.isfinite(_hit_sphere(o, d[rays], cen, rad))]
    top = in_sphere(P, np.arange(nr))
    for group in _clusters(P, F, 16 * chunk_tris) if len(top) else []:
        gcand = in_sphere(P[F[group]].reshape(-1, 3), top)
        for cl in _clusters(P, F[group], chunk_tris) if len(gcand) else []:
            cl = group[cl]
            cand = in_sphere(P[F[cl]].reshape(-1, 3), gcand)
            if len(cand):
                _mt_cluster(o, d, P, F, cl, cand, chunk_rays, tbest, tri, bu, bv)
    return tbest, tri, bu, bv


def _mt_cluster(o, d, P, F, cl, cand, chunk_rays, tbest, tri, bu, bv):
    """Möller–Trumbore of the rays `cand` against the triangles `cl`, keeping the nearest
    hit in tbest / tri / bu / bv."""
    v0a = P[F[cl, 0]]
    e1a = P[F[cl, 1]] - v0a
    e2a = P[F[cl, 2]] - v0a
    tva = o - v0a
    qva = np.cross(tva, e1a)
    tnum = np.einsum("tk,tk->t", qva, e2a)
    for r0 in range(0, len(cand), chunk_rays):
        rc = cand[r0:r0 + chunk_rays]
        dc = d[rc]
        pv = np.cross(dc[:, None, :], e2a[None])
        det = np.einsum("rtk,tk->rt", pv, e1a)
        inv = 1.0 / np.where(np.abs(det) > 1e-14, det, np.nan)
        u = np.einsum("rtk,tk->rt", pv, tva) * inv
        v = (dc @ qva.T) * inv
        t = tnum[None, :] * inv
        ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-6)
        t = np.where(ok, t, np.inf)
        ar = np.arange(len(rc))
        k = np.argmin(t, axis=1)
        tk = t[ar, k]
        better = tk < tbest[rc]
        sel = rc[better]
        tbest[sel] = tk[better]
        tri[sel] = cl[k[better]]
        bu[sel] = u[ar, k][better]
        bv[sel] = v[ar, k][better]


def cast(scene: Scene, o, d, meshes):
    """-> t (N,), object index (N,) (-1 = background), normals (N, 3) (shading normals,
    planes and meshes face the viewer)."""
    n = len(d)
    tbest = np.full(n, np.inf)
    oid = np.full(n, -1, np.int64)
    normal = np.zeros((n, 3))
    mesh_hits = {}
    for k, ob in enumerate(scene.objects):
        if ob.shape == "sphere":
            t = _hit_sphere(o, d, ob.center, ob.radius)
        elif ob.shape == "plane":
            t = _hit_plane(o, d, ob.center, ob.normal, ob.size)
        else:
            t, tri, bu, bv = _hit_mesh(o, d, meshes[k])
            mesh_hits[k] = (tri, bu, bv)
        better = t < tbest
        tbest = np.where(better, t, tbest)
        oid = np.where(better, k, oid)
    p = o + np.where(np.isfinite(tbest), tbest, 0)[:, None] * d
    for k, ob in enumerate(scene.objects):
        sel = oid == k
        if not np.any(sel):
            continue
        if ob.shape == "sphere":
            normal[sel] = normalize(p[sel] - ob.center)
        elif ob.shape == "plane":
            normal[sel] = ob.normal
        else:
            tri, bu, bv = mesh_hits[k]
            m = meshes[k]
            f = m.faces[tri[sel]]
            u, v = bu[sel][:, None], bv[sel][:, None]
            normal[sel] = normalize((1 - u - v) * m.normals[f[:, 0]] + u * m.normals[f[:, 1]]
                                    + v * m.normals[f[:, 2]])
        if ob.shape != "sphere":  # two-sided: face the viewer
            flip = np.einsum("ij,ij->i", normal[sel], d[sel]) > 0
            nn = normal[sel]
            nn[flip] *= -1
            normal[sel] = nn
    return tbest, oid, normal, p


def load_meshes(scene: Scene, limit=None):
    meshes = {k: ob.mesh for k, ob in enumerate(scene.objects) if ob.shape == "gltf"}
    n = sum(len(m.faces) for m in meshes.values())
    if limit is not None and n > limit:
        paths = sorted({str(ob.path) for ob in scene.objects if ob.shape == "gltf"})
        raise ToolError(f"{', '.join(paths)}: {n} triangles is too many for the brute-force "
                        f"reference (limit {limit}); use --method mitsuba")
    return meshes


# --------------------------------------------------------------------------------------------
# brute force
# --------------------------------------------------------------------------------------------

def _reflect(i, n):
    return i - 2 * np.einsum("ij,ij->i", i, n)[:, None] * n


def shade_lights(scene: Scene, mat, p, n, v):
    """The renderer's Phong light terms (shaders/common.wgsl phong_direct; no shadows):
    diffuse ⊗ c max(0, n·l) + specular ⊗ c max(0, r·v)^s with r = reflect(−l, n)
    (lighting "blinn-phong": max(0, n·h)^s; "lambert": no specular), only where n·l > 0;
    point lights divided by c + l·d + q·d² (attenuation, default [1, 0, 0])."""
    out = np.zeros_like(p)
    for li in scene.lights:
        if li.kind == "point":
            to = li.position - p
            dist = np.linalg.norm(to, axis=1)
            l = to / np.maximum(dist, 1e-6)[:, None]
            k = li.attenuation
            att = 1.0 / np.maximum(k[0] + k[1] * dist + k[2] * dist * dist, 1e-6)
        else:
            l = np.broadcast_to(-li.direction, p.shape)
            att = np.ones(len(p))
        ndl = np.einsum("ij,ij->i", n, l)
        lit = ndl > 0
        rad = li.color[None, :] * att[:, None]
        c = mat.diffuse * rad * ndl[:, None]
        if mat.lighting in ("blinn-phong", "pbr"):   # pbr: its factors' Phong reading
            h = normalize(l + v)
            c = c + mat.specular * rad * (np.maximum(np.einsum("ij,ij->i", n, h), 0)
                                          ** mat.shininess)[:, None]
        elif mat.lighting == "phong":
            r = _reflect(-l, n)
            c = c + mat.specular * rad * (np.maximum(np.einsum("ij,ij->i", r, v), 0)
                                          ** mat.shininess)[:, None]
        out += np.where(lit[:, None], c, 0.0)
    return out


AUTO_EXACT_NORMALS = 40_000


def render_bruteforce(scene: Scene, aa: int = 1, irradiance: str = "auto", log=None):
    """-> (image (H, W, 3), mask (H, W)). irradiance: 'exact' (brute-force E for every distinct
    pixel normal), 'cube:N' (seamless bilinear lookup in an N² brute-force irradiance cube) or
    'auto' (exact up to AUTO_EXACT_NORMALS distinct normals, else cube:64)."""
    cam = scene.camera
    probe = scene.probe.load()
    meshes = load_meshes(scene, MAX_BRUTE_TRIANGLES)
    H, W = cam.height, cam.width
    d = cam.rays(aa).reshape(-1, 3)
    o = cam.position
    t, oid, n, p = cast(scene, o, d, meshes)
    col = np.zeros((len(d), 3))
    bg = oid < 0
    if np.any(bg) and scene.background:
        col[bg] = probe.lookup(d[bg])
    hit = ~bg
    if np.any(hit):
        E = np.zeros((len(d), 3))
        nn = n[hit]
        uq, inv = np.unique(np.round(nn, 9), axis=0, return_inverse=True)
        if not scene.diffuse_ibl:
            irradiance = "none"
        if irradiance == "none":
            pass
        elif irradiance == "auto":
            irradiance = "exact" if len(uq) <= AUTO_EXACT_NORMALS else "cube:64"
        if irradiance == "none":
            pass
        elif irradiance == "exact":
            if log:
                log(f"brute force: E(n) for {len(uq)} distinct normals")
            E[hit] = irradiance_bruteforce(probe, normalize(uq))[inv.reshape(-1)]
        elif irradiance.startswith("cube:"):
            try:
                size = int(irradiance.split(":", 1)[1])
            except ValueError:
                raise ToolError(f"bad --irradiance {irradiance!r} (exact, auto or cube:N)") \
                    from None
            if log:
                log(f"brute force: E(n) from a {size}² brute-force irradiance cube "
                    f"({len(uq)} distinct normals)")
            cube = irradiance_cube(probe, size)
            from .layouts import GpuCube, sample_image
            E[hit] = sample_image(cube, GpuCube(size), nn)
        else:
            raise ToolError(f"unknown --irradiance {irradiance!r} (exact, auto or cube:N)")
        amb = scene.ambient_color()
        for k, ob in enumerate(scene.objects):
            sel = oid == k
            if not np.any(sel):
                continue
            m = ob.material
            v = -d[sel]
            base = (m.ambient * amb + shade_lights(scene, m, p[sel], n[sel], v)
                    + m.diffuse * E[sel] / math.pi)
            c = (1 - m.reflectivity) * base
            if m.reflectivity != 0:
                r = _reflect(d[sel], n[sel])
                if m.reflection_shininess is None:
                    seen = probe.lookup(r)
                else:   # the normalised Phong lobe about r, over every probe texel
                    if log:
                        log(f"brute force: Phong lobe n = {m.reflection_shininess:g} "
                            f"for {len(r)} rays")
                    seen = phong_lobe_bruteforce(probe, m.reflection_shininess, r)
                c = c + m.reflectivity * np.asarray(m.reflection_tint) * seen
            col[sel] = c
    img = col.reshape(H, W, aa * aa, 3).mean(axis=2)
    mask = hit.reshape(H, W, aa * aa).mean(axis=2)
    return img.astype(np.float32), mask.astype(np.float32)


def object_mask(scene: Scene, aa: int = 2):
    """Fraction of aa x aa sub-pixel rays that hit an object (H, W)."""
    meshes = load_meshes(scene)
    d = scene.camera.rays(aa).reshape(-1, 3)
    _, oid, _, _ = cast(scene, scene.camera.position, d, meshes)
    return (oid >= 0).reshape(scene.camera.height, scene.camera.width, aa * aa).mean(axis=2)


def background(scene: Scene, aa: int = 1):
    """The bare background: the probe in every pixel's view direction."""
    probe = scene.probe.load()
    d = scene.camera.rays(aa)
    return probe.lookup(d).mean(axis=2).astype(np.float32)


# --------------------------------------------------------------------------------------------
# Mitsuba 3
# --------------------------------------------------------------------------------------------

_VARIANT = None


def _llvm_libs():
    out = []
    for d in ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64",
              "/usr/lib"):
        try:
            out += sorted(f for f in os.listdir(d) if f.startswith("libLLVM"))
        except OSError:
            pass
    return out


_PROBE_SCRIPT = """
import mitsuba as mi
mi.set_variant('llvm_ad_rgb')
s = mi.load_dict({'type': 'scene', 'integrator': {'type': 'path'},
  'sensor': {'type': 'perspective', 'film': {'type': 'hdrfilm', 'width': 4, 'height': 4}},
  'e': {'type': 'envmap', 'bitmap': mi.Bitmap(__import__('numpy').ones((4, 8, 3), 'float32'))},
  'b': {'type': 'sphere', 'center': [0, 0, 3]}})
img = mi.render(s, spp=4)
import numpy as np; assert np.isfinite(np.array(img)).all()
print('ok')
"""


def choose_variant(requested: str | None = None) -> str:
    """llvm_ad_rgb when it works on this machine (libLLVM new enough), else scalar_rgb.
    The check renders a tiny scene in a subprocess (an LLVM too old for Dr.Jit aborts the
    process), once per process; PYTOOLS_MITSUBA_VARIANT overrides."""
    global _VARIANT
    try:
        import mitsuba as mi
    except ImportError:
        raise ToolError("mitsuba is not installed (pip install mitsuba)") from None
    req = requested or os.environ.get("PYTOOLS_MITSUBA_VARIANT")
    if req and req != "auto":
        if req not in mi.variants():
            raise ToolError(f"mitsuba variant {req!r} not available ({', '.join(mi.variants())})")
        return req
    if _VARIANT is None:
        _VARIANT = "scalar_rgb"
        if "llvm_ad_rgb" in mi.variants():
            try:
                r = subprocess.run([sys.executable, "-c", _PROBE_SCRIPT], capture_output=True,
                                   text=True, timeout=120)
                if r.returncode == 0 and "ok" in r.stdout:
                    _VARIANT = "llvm_ad_rgb"
            except (OSError, subprocess.TimeoutExpired):
                pass
    return _VARIANT


ENVMAP_UPSAMPLE = 8
ENVMAP_MAX_HEIGHT = 4097   # rows: 1k lat-long probes (512 rows) still get 8x (9216 x 4097)

_ENVMAP_CACHE: dict = {}


def envmap_grid(probe: Probe, upsample: int = ENVMAP_UPSAMPLE,
                max_height: int = ENVMAP_MAX_HEIGHT) -> tuple[int, int, int, int]:
    """-> (height, width, row factor, column factor) of the Mitsuba lat-long grid for a probe.

    Lat-long probes (H rows, W columns): rows fv·H + 1 with fv the even number >= upsample,
    columns fu·W with fu the odd number >= upsample (8 -> 8 and 9). Then every texel centre of
    the probe, u = (i + ½)/W, v = (k + ½)/H, lies on a Mitsuba grid line
    (u = (fu·i + (fu − 1)/2 + ½)/(fu·W), v = (fv·k + fv/2)/(fv·H)); our lookup is bilinear
    between those centres, and a bilinear patch sampled on a finer grid that contains its
    corners is reproduced exactly by Mitsuba's bilinear interpolation: the hand-off is exact
    (to float rounding) at any such factor, also at 1 x 2. A factor that is not aligned (8 in
    both directions) leaves kinks between grid lines (measured: max error 22 % in a pixel,
    docs/pytools.md). Other layouts are not bilinear in (u, v): their grid is `upsample` x the
    height of a lat-long grid with as many texels (sqrt(texels/2), at least 16) plus one, and
    twice as wide. Where the grid would exceed `max_height` rows the factors shrink (lat-long:
    to the largest even fv that fits, at least 2, and fu = fv − 1)."""
    f = max(1, int(upsample))
    if probe.name == "latlong":
        H, W = probe.layout.H, probe.layout.W
        fv, fu = f + f % 2, f + 1 - f % 2
        if fv * H + 1 > max_height:
            fv = max(2, (max_height - 1) // H // 2 * 2)
            fu = fv - 1
        return fv * H + 1, fu * W, fv, fu
    h0 = int(max(16, round(math.sqrt(int(probe.valid.sum()) / 2))))
    if f * h0 + 1 > max_height:
        f = max(1, (max_height - 1) // h0)
    return f * h0 + 1, 2 * f * h0, f, f


def _latlong_on_mitsuba_grid(img: np.ndarray, height: int, width: int) -> np.ndarray:
    """Our bilinear lat-long lookup (layouts.sample_image: texel centres at ((i+½)/W, (j+½)/H),
    wrapping in u, clamping at the poles) evaluated at Mitsuba's grid points
    u = (i + ½)/width, v = j/(height − 1). The lookup is separable in (u, v), so it is done
    as two 1-D linear interpolations (fast, little memory; equal to Probe.lookup in the
    directions of those (u, v) to float rounding, see test_reference.py)."""
    H, W = img.shape[:2]
    src = img.astype(np.float32, copy=False)
    y = np.arange(height, dtype=np.float64) / (height - 1) * H - 0.5
    y0 = np.floor(y)
    fy = (y - y0).astype(np.float32)
    y0 = y0.astype(np.int64)
    y1 = np.clip(y0 + 1, 0, H - 1)
    y0 = np.clip(y0, 0, H - 1)
    x = (np.arange(width, dtype=np.float64) + 0.5) / width * W - 0.5
    x0 = np.floor(x)
    fx = (x - x0).astype(np.float32)
    x0 = x0.astype(np.int64)
    x1 = np.mod(x0 + 1, W)
    x0 = np.mod(x0, W)
    out = np.empty((height, width, 3), np.float32)
    step = max(1, (1 << 22) // max(1, width))          # about 4M texels per chunk
    for r0 in range(0, height, step):
        sl = slice(r0, min(height, r0 + step))
        a = fy[sl, None, None]
        rows = (1 - a) * src[y0[sl]] + a * src[y1[sl]]          # (h, W, 3)
        b = fx[None, :, None]
        out[sl] = (1 - b) * rows[:, x0] + b * rows[:, x1]
    return out


def mitsuba_envmap_image(probe: Probe, upsample: int = ENVMAP_UPSAMPLE) -> np.ndarray:
    """The probe (in its own frame: no rotation, no intensity) as the bitmap of a Mitsuba 3
    `envmap`. Mitsuba's envmap uses our direction formula (u = atan2(x, −z)/2π,
    v = acos(y)/π) and places column i at u = (i + ½)/W (texel centres, like ours) but row j at
    v = j/(H − 1) (first and last rows on the poles; ours, pbrt's and OpenEXR's: (j + ½)/H). So
    the bitmap is our bilinear lookup (Probe.lookup) sampled at Mitsuba's grid points, on the
    grid of envmap_grid: 8x finer than the probe (9x in u) and aligned with its texel centres,
    so that Mitsuba's own, second bilinear interpolation reproduces our lookup exactly.

    For comparisons only: upsample=0 hands the probe's own pixels over unchanged (rows half a
    texel off); upsample=-k the unaligned k x grid (rows kH + 1, columns 2kH; -2 is the
    old hand-off, docs/pytools.md). Lat-long probes only."""
    from .layouts import latlong_uv_to_dir
    if upsample <= 0:
        if probe.name != "latlong":
            raise ToolError(f"{probe.path}: only lat-long probes have the comparison hand-offs")
        if upsample == 0:
            return np.ascontiguousarray(probe.image, dtype=np.float32)
        height = -upsample * probe.layout.H + 1
        return _latlong_on_mitsuba_grid(probe.image, height, 2 * (height - 1))
    height, width, _, _ = envmap_grid(probe, upsample)
    key = (id(probe.image), probe.image.shape, probe.name, height, width)
    hit = _ENVMAP_CACHE.get(key)
    if hit is not None and hit[0] is probe.image:
        return hit[1]
    if probe.name == "latlong":
        env = _latlong_on_mitsuba_grid(probe.image, height, width)
    else:
        plain = Probe(probe.image, probe.layout)
        env = np.empty((height, width, 3), np.float32)
        u = (np.arange(width) + 0.5) / width
        step = max(1, (1 << 20) // width)
        for r0 in range(0, height, step):
            j = np.arange(r0, min(height, r0 + step))
            uu, vv = np.meshgrid(u, j / (height - 1))
            env[j] = plain.lookup(latlong_uv_to_dir(uu, vv))
    _ENVMAP_CACHE.clear()            # keep one (up to 450 MB)
    _ENVMAP_CACHE[key] = (probe.image, env)
    return env


def _rgb(v):
    return {"type": "rgb", "value": [float(x) for x in v]}


def material_components(mat) -> dict:
    """The renderer's material as pure lobes and their weights:
    (1 − r)·diffuse (Lambertian, albedo = diffuse), (1 − r)·glossy (Phong-like, see
    phong_like; not for lighting = "lambert"), r·mirror (perfect 'conductor', no Fresnel)."""
    if getattr(mat, "lighting", None) == "pbr":
        return {"pbr": 1.0}   # one lobe: Mitsuba's own microfacet model (_bsdf_component)
    r = float(np.clip(mat.reflectivity, 0.0, 1.0))
    out = {}
    if r < 1 and np.max(mat.diffuse) > 0:
        out["diffuse"] = 1 - r
    if r < 1 and np.max(mat.specular) > 0 and mat.lighting != "lambert":
        out["glossy"] = 1 - r
    if r > 0:
        out["mirror"] = r
    return out


def phong_like(mat):
    """Beckmann α and reflectance scale of the 'Phong-like' lobe. Blinn-Phong (n·h)^s ≈ Beckmann
    with α² = 2/(s+2); Phong (r·v)^s ≈ (n·h)^(4s) (the angle between r and v is about twice the
    one between n and h). The scale matches the renderer's highlight peak specular ⊗ c: a
    no-Fresnel Beckmann lobe lit by irradiance π c peaks at c/(4 α² cos θ_o) = c (s'+2)/8 at
    normal view, so the reflectance is specular · 8/(s'+2)."""
    s_eff = mat.shininess * (4.0 if mat.lighting == "phong" else 1.0)
    return math.sqrt(2.0 / (s_eff + 2.0)), 8.0 / (s_eff + 2.0)


def _bsdf_component(mat, comp: str, two_sided: bool, glossy_gain: float = 1.0):
    if comp == "pbr" and mat.metallic >= 1.0:
        # glTF's metal: GGX with α = r², F = Schlick(base); Mitsuba's roughconductor with
        # material "none" has F = specular_reflectance (exact for white metal), a separable
        # Smith G (glTF's is height-correlated) and single scattering only (docs/pbr.md,
        # "Against a path tracer")
        b = {"type": "roughconductor", "material": "none", "distribution": "ggx",
             "alpha": max(float(mat.roughness) ** 2, 1e-3), "specular_reflectance": _rgb(mat.base_color)}
    elif comp == "pbr":
        # a dielectric or a mix: Mitsuba's principled BSDF (Disney diffuse, not Lambert's)
        b = {"type": "principled", "base_color": _rgb(mat.base_color), "metallic": float(mat.metallic),
             "roughness": float(mat.roughness), "specular": 0.5 * ((mat.ior - 1) / (mat.ior + 1)) ** 2 / 0.04}
    elif comp == "diffuse":
        b = {"type": "diffuse", "reflectance": _rgb(mat.diffuse)}
    elif comp == "glossy":
        a, scale = phong_like(mat)
        b = {"type": "roughconductor", "material": "none", "distribution": "beckmann",
             "alpha": a, "specular_reflectance": _rgb(np.asarray(mat.specular) * scale
                                                      / glossy_gain)}
    elif comp == "mirror" and mat.reflection_shininess is not None:
        # Mitsuba has no Phong lobe about R: the Beckmann lobe of the same width (α² =
        # 2/(4n + 2), as phong_like), an approximation; --method bruteforce is exact
        a = math.sqrt(2.0 / (4.0 * mat.reflection_shininess + 2.0))
        b = {"type": "roughconductor", "material": "none", "distribution": "beckmann",
             "alpha": a, "specular_reflectance": _rgb(mat.reflection_tint)}
    elif comp == "mirror":
        b = {"type": "conductor", "material": "none",
             "specular_reflectance": _rgb(mat.reflection_tint)}
    else:  # black
        b = {"type": "diffuse", "reflectance": _rgb([0, 0, 0])}
    return {"type": "twosided", "bsdf": b} if two_sided else b


def glossy_gain(scene: Scene) -> float:
    """Mitsuba accepts reflectances <= 1 only: the glossy pass divides every glossy reflectance
    by this gain (>= 1) and the composite multiplies the pass by it (the glossy pass is direct
    light only, max_depth 2, so this is exact)."""
    g = 1.0
    for ob in scene.objects:
        if "glossy" in material_components(ob.material):
            g = max(g, float(np.max(ob.material.specular)) * phong_like(ob.material)[1])
    return g


def _bsdf(mat, two_sided: bool, comp: str | None = None, gain: float = 1.0):
    """Mitsuba BSDF of a material. Mitsuba's 'blendbsdf' is biased under MIS when its two
    lobes have different pdfs (its sample() reports the chosen lobe's pdf, its pdf() the
    mixture's), so mixed materials are never blended: with comp=None the material's single
    lobe is used (black if it has none); otherwise the named lobe (black if absent), and
    render_mitsuba composites one render per lobe."""
    comps = material_components(mat)
    if comp is None:
        comp = next(iter(comps), "black")   # _needs_lobes: a single lobe of weight 1
    elif comp not in comps:
        comp = "black"
    return _bsdf_component(mat, comp, two_sided, gain)


def mitsuba_scene_dict(scene: Scene, spp: int, max_depth: int, tmpdir: Path,
                       probe: Probe | None = None, comp: str | None = None, gain: float = 1.0,
                       envmap_upsample: int = ENVMAP_UPSAMPLE, env: np.ndarray | None = None):
    """The Mitsuba scene dict. The probe reaches Mitsuba only here, always as the bitmap of
    mitsuba_envmap_image (resampled onto Mitsuba's grid; `env` passes one already made)."""
    import mitsuba as mi
    cam = scene.camera
    T = mi.ScalarTransform4f
    d = {"type": "scene",
         "integrator": {"type": "path", "max_depth": int(max_depth),
                        "hide_emitters": not scene.background},
         "sensor": {"type": "perspective", "fov_axis": "y", "fov": float(cam.fov_y_deg),
                    "near_clip": 1e-3, "far_clip": 1e5,
                    "to_world": T().look_at(origin=[float(x) for x in cam.position],
                                            target=[float(x) for x in cam.look_at],
                                            up=[float(x) for x in cam.up]),
                    "sampler": {"type": "independent", "sample_count": int(spp)},
                    "film": {"type": "hdrfilm", "width": cam.width, "height": cam.height,
                             "rfilter": {"type": "box"}, "pixel_format": "rgb"}}}
    ps = scene.probe
    if ps.color is not None:
        d["environment"] = {"type": "constant",
                            "radiance": _rgb(np.asarray(ps.color) * ps.intensity)}
    else:
        if env is None:
            env = mitsuba_envmap_image(probe or ps.load(), upsample=envmap_upsample)
        d["environment"] = {"type": "envmap", "bitmap": mi.Bitmap(env), "scale": ps.intensity,
                            "to_world": T().rotate(axis=[0, 1, 0], angle=ps.rotation_y_deg)}
    centres = []
    for k, ob in enumerate(scene.objects):
        if ob.shape == "sphere":
            d[f"obj{k}"] = {"type": "sphere", "center": [float(x) for x in ob.center],
                            "radius": float(ob.radius), "bsdf": _bsdf(ob.material, False, comp, gain)}
            centres.append(ob.center)
        elif ob.shape == "plane":
            t1, t2 = plane_axes(ob.normal)
            M = np.eye(4)
            M[:3, 0] = t1 * ob.size / 2
            M[:3, 1] = t2 * ob.size / 2
            M[:3, 2] = ob.normal
            M[:3, 3] = ob.center
            d[f"obj{k}"] = {"type": "rectangle", "to_world": T(M.tolist()),
                            "bsdf": _bsdf(ob.material, True, comp, gain)}
            centres.append(ob.center)
        else:
            mesh = ob.mesh
            ply = tmpdir / f"obj{k}.ply"
            textured = ob.material.gltf is not None and comp in (None, "pbr")
            if textured:
                tex = gltf_textures.mitsuba_material(ob.material, mesh)
                write_ply(ply, mesh, uv=mesh.uv[tex["texcoord"]])
                d[f"obj{k}"] = {"type": "ply", "filename": str(ply), "face_normals": False,
                                "bsdf": tex["bsdf"]}
                if "emitter" in tex:
                    d[f"obj{k}"]["emitter"] = tex["emitter"]
            else:
                write_ply(ply, mesh)
                d[f"obj{k}"] = {"type": "ply", "filename": str(ply), "face_normals": False,
                                "bsdf": _bsdf(ob.material, True, comp, gain)}
            centres.append(mesh.positions.mean(axis=0))
    for k, li in enumerate(scene.lights):
        if li.kind == "directional":
            d[f"light{k}"] = {"type": "directional",
                              "direction": [float(x) for x in li.direction],
                              "irradiance": _rgb(math.pi * li.color)}
        elif li.kind == "point":
            # the renderer's point light falls off as 1/(c + l d + q d²) (default: not at all),
            # Mitsuba's as 1/d²: match them at the distance of the nearest object centre
            dist = min((np.linalg.norm(li.position - c) for c in centres), default=1.0)
            k_ = li.attenuation
            fall = max(k_[0] + k_[1] * dist + k_[2] * dist * dist, 1e-6)
            d[f"light{k}"] = {"type": "point", "position": [float(x) for x in li.position],
                              "intensity": _rgb(math.pi * li.color * dist * dist / fall)}
    return d


def _progress(done, total, t0, width=30, stream=sys.stderr):
    frac = done / total
    bar = "#" * int(round(frac * width)) + "-" * (width - int(round(frac * width)))
    el = time.perf_counter() - t0
    eta = el / frac - el if frac > 0 else 0
    stream.write(f"\rmitsuba [{bar}] {done}/{total} passes  {el:6.1f} s  eta {eta:5.1f} s")
    if done == total:
        stream.write("\n")
    stream.flush()


def _needs_lobes(scene: Scene) -> list:
    """[] when every material is one pure diffuse or mirror lobe of weight 1 (one render),
    else the lobes to render separately. The glossy (Phong-like) lobe is rendered without the
    environment, lit by the scene's lights only, as the renderer applies specular to lights
    only; the background then comes from a non-glossy lobe render, or from an extra 'black'
    pass (every object black, the environment on)."""
    lobes = set()
    single = True
    for ob in scene.objects:
        c = material_components(ob.material)
        lobes |= set(c)
        if len(c) > 1 or any(w != 1.0 for w in c.values()) or "glossy" in c:
            single = False
    if single:
        return []
    out = sorted(lobes - {"glossy"})
    if not out:
        out = ["black"]
    return out + (["glossy"] if "glossy" in lobes else [])


def _lobe_weights(scene: Scene, lobes, aa: int = 2):
    """Per-pixel composite weight of each lobe render: the mean over aa x aa sub-pixel rays of
    the hit object's lobe weight; background rays count for the first lobe (never the glossy
    one, which is rendered without the environment)."""
    meshes = load_meshes(scene)
    d = scene.camera.rays(aa).reshape(-1, 3)
    _, oid, _, _ = cast(scene, scene.camera.position, d, meshes)
    H, W = scene.camera.height, scene.camera.width
    out = {}
    for i, lobe in enumerate(lobes):
        w = np.zeros(len(d))
        for k, ob in enumerate(scene.objects):
            w[oid == k] = material_components(ob.material).get(lobe, 0.0)
        if i == 0:
            w[oid < 0] = 1.0
        out[lobe] = w.reshape(H, W, aa * aa).mean(axis=2)
    return out


def render_mitsuba(scene: Scene, spp: int = 64, max_depth: int = 8, variant: str | None = None,
                   passes: int | None = None, progress: bool = True, seed: int = 0,
                   envmap_upsample: int = ENVMAP_UPSAMPLE, halves: list | None = None):
    """-> (image (H, W, 3) float32, variant). The render is split into passes (independent
    seeds, averaged) so that a progress bar can be shown. With a list `halves` and at least 2
    passes, the means of the first and of the second half of the passes (independent
    estimates, each with half the samples) are appended to it: |A - B| / 2 is distributed
    as the image's own Monte Carlo error. Materials that mix lobes (diffuse,
    glossy, mirror with 0 < reflectivity < 1, or diffuse + specular) are rendered once per lobe
    with pure BSDFs and composited per pixel by the lobe weights of the object each pixel sees
    (exact for max_depth 2; deeper bounces see other objects through the same lobe).
    The probe is handed over as mitsuba_envmap_image(probe, upsample=envmap_upsample): our
    lookup on Mitsuba's grid, 8x finer and aligned by default (0 and negative values: the
    older hand-offs, only for measuring what the resampling buys)."""
    var = choose_variant(variant)
    import mitsuba as mi
    mi.set_variant(var)
    if passes is None:
        passes = max(1, min(16, spp // 4))
    passes = max(1, min(passes, spp))
    per = [spp // passes + (1 if i < spp % passes else 0) for i in range(passes)]
    lobes = _needs_lobes(scene)
    runs = lobes or [None]
    H, W = scene.camera.height, scene.camera.width
    total = passes * len(runs)
    done = 0
    out = np.zeros((H, W, 3))
    half = [np.zeros((H, W, 3)), np.zeros((H, W, 3))]
    n_first = sum(per[:passes // 2])
    weights = _lobe_weights(scene, lobes) if lobes else None
    probe = scene.probe.load() if scene.probe.color is None else None
    env = mitsuba_envmap_image(probe, upsample=envmap_upsample) if probe is not None else None
    t0 = time.perf_counter()
    if progress:
        _progress(0, total, t0)
    with tempfile.TemporaryDirectory(prefix="pytools_mi_") as td:
        for comp in runs:
            try:
                gain = glossy_gain(scene) if comp == "glossy" else 1.0
                sd = mitsuba_scene_dict(scene, spp, 2 if comp == "glossy" else max_depth,
                                        Path(td), probe=probe, comp=comp, gain=gain,
                                        envmap_upsample=envmap_upsample, env=env)
                if comp == "glossy":   # lights only: the renderer's specular ignores the probe
                    sd.pop("environment", None)
                    sd["integrator"]["hide_emitters"] = True
                msc = mi.load_dict(sd)
            except ToolError:
                raise
            except Exception as exc:
                msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else repr(exc)
                raise ToolError(f"{scene.path}: mitsuba could not load the scene: {msg}") \
                    from None
            acc = [np.zeros((H, W, 3)), np.zeros((H, W, 3))]
            for i, n in enumerate(per):
                img = np.array(mi.render(msc, spp=n, seed=seed * 1000 + i))
                acc[i >= passes // 2] += img[..., :3] * n
                done += 1
                if progress:
                    _progress(done, total, t0)
            w = (gain if comp == "glossy" else 1.0) * (1.0 if comp is None
                                                       else weights[comp][..., None])
            out += (acc[0] + acc[1]) / spp * w
            if passes >= 2:
                half[0] += acc[0] / n_first * w
                half[1] += acc[1] / (spp - n_first) * w
    if halves is not None and passes >= 2:
        halves += [half[0].astype(np.float32), half[1].astype(np.float32)]
    return out.astype(np.float32), var


# --------------------------------------------------------------------------------------------
# command
# --------------------------------------------------------------------------------------------

def run_reference(scene_path, out, method="bruteforce", aa=1, irradiance="auto", spp=64,
                  max_depth=8, variant=None, passes=None, progress=True, log=print):
    scene = load_scene(scene_path)
    t = time.perf_counter()
    info = {"scene": str(scene_path), "method": method}
    if method == "bruteforce":
        img, mask = render_bruteforce(scene, aa=aa, irradiance=irradiance, log=log)
        info.update(aa=aa, irradiance=irradiance)
    elif method == "mitsuba":
        img, var = render_mitsuba(scene, spp=spp, max_depth=max_depth, variant=variant,
                                  passes=passes, progress=progress)
        mask = object_mask(scene, aa=2)
        info.update(spp=spp, max_depth=max_depth, variant=var)
    else:
        raise ToolError(f"unknown method {method!r} (bruteforce, mitsuba)")
    info["seconds"] = round(time.perf_counter() - t, 3)
    pio.write_exr(out, img, extra={"mask": mask},
                  attrs={"pytools_reference": json.dumps(info)})
    log(f"wrote {out} ({scene.camera.width}x{scene.camera.height}, {method}, "
        f"{info['seconds']:.1f} s)")
    return img, mask, info


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_reference(a):
    run_reference(a.scene, a.out, method=a.method, aa=a.aa, irradiance=a.irradiance,
                  spp=a.spp, max_depth=a.max_depth, variant=a.variant, passes=a.passes,
                  progress=not a.no_progress, log=cli.log)
    return 0


def add_arguments(sub):
    """The reference subcommand of `python -m pytools`."""
    s = sub.add_parser("reference", help="reference image of a renderer TOML scene "
                       "(brute force or Mitsuba 3)")
    s.add_argument("scene")
    s.add_argument("--out", required=True, help="output EXR (R, G, B, mask)")
    s.add_argument("--method", choices=("bruteforce", "mitsuba"), default="bruteforce")
    s.add_argument("--aa", type=int, default=1,
                   help="bruteforce: aa x aa stratified samples per pixel (default 1: centre)")
    s.add_argument("--irradiance", default="auto",
                   help="bruteforce: 'exact' (brute-force E for every distinct pixel normal), "
                        "'cube:N' (bilinear in an N² brute-force irradiance cube) or 'auto' "
                        "(exact up to 40000 distinct normals, else cube:64; default)")
    s.add_argument("--spp", type=int, default=64, help="mitsuba: samples per pixel")
    s.add_argument("--max-depth", type=int, default=8,
                   help="mitsuba: path depth (default 8; 2 = direct lighting only, closest to "
                        "the renderer's model; -1 = unlimited)")
    s.add_argument("--variant", default=None,
                   help="mitsuba variant (default: llvm_ad_rgb if it works here, else "
                        "scalar_rgb)")
    s.add_argument("--passes", type=int, default=None, help="mitsuba: passes (progress bar)")
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(fn=cmd_reference)
