"""Probe prefiltering: SH, brute-force irradiance, prefiltered specular mips (Phong and GGX).

The output folder ("static prefiltered probe") is documented in docs/pytools.md.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from . import brdf as _brdf
from . import cli
from . import io as pio
from . import schema as _schema
from . import sh as shm
from .io import ToolError
from .layouts import (
    GpuCube,
    cube_dir_to_face_uv,
    cube_face_solid_angles,
    cube_face_uv_to_dir,
    normalize,
)
from .probe import LAYOUT_HELP, Probe, load_probe, resample

FORMAT_NAME = "ibl-prefiltered-probe"
FORMAT_VERSION = 1
STRIP_DESC = ("GPU cube strip: width N, height 6N, faces +X,-X,+Y,-Y,+Z,-Z top to bottom, "
              "face (u, v) = ((i+0.5)/N, (j+0.5)/N) with v downwards, direction per the GPU "
              "cube table of docs/conventions.md")


# --------------------------------------------------------------------------------------------
# brute-force cosine convolution (exact to the probe's texels)
# --------------------------------------------------------------------------------------------

def irradiance_bruteforce(probe_or_texels, normals, chunk_out: int = 1024,
                          chunk_src: int = 16384) -> np.ndarray:
    """E(n) = Σ_i L_i Ω_i max(0, n·d_i) over every source texel i (exact solid angles).
    normals: (..., 3) -> (..., 3) float64."""
    normals = np.asarray(normals, dtype=np.float64)
    if isinstance(probe_or_texels, Probe):
        if probe_or_texels.constant is not None:   # uniform environment: exactly π L
            return np.broadcast_to(math.pi * probe_or_texels.constant,
                                   normals.shape[:-1] + (3,)).copy()
        d, om, rad = probe_or_texels.texels()
    else:
        d, om, rad = probe_or_texels
    D = np.ascontiguousarray(d, dtype=np.float32)
    Wt = np.ascontiguousarray(rad * om[:, None], dtype=np.float32)
    normals = np.asarray(normals, dtype=np.float64)
    shp = normals.shape[:-1]
    N = normals.reshape(-1, 3).astype(np.float32)
    E = np.zeros((len(N), 3))
    for i in range(0, len(N), chunk_out):
        n = N[i:i + chunk_out]
        acc = np.zeros((len(n), 3))
        for j in range(0, len(D), chunk_src):
            C = n @ D[j:j + chunk_src].T
            np.maximum(C, 0, out=C)
            acc += C @ Wt[j:j + chunk_src]
        E[i:i + chunk_out] = acc
    return E.reshape(shp + (3,))


def irradiance_cube(probe: Probe, size: int) -> np.ndarray:
    """(6N, N, 3) GPU cube strip of the irradiance E at texel centres."""
    if not 1 <= size <= 256:
        raise ToolError(f"irradiance size must be in 1..256, got {size}")
    d, _ = GpuCube(size).texel_dirs()
    return irradiance_bruteforce(probe, d).astype(np.float32)


# --------------------------------------------------------------------------------------------
# cube mip chain with trilinear lookup (source of the importance-sampled prefilters)
# --------------------------------------------------------------------------------------------

class CubeMips:
    """A GPU-convention cube with a box-filtered (solid-angle weighted) mip chain."""

    def __init__(self, strip: np.ndarray):
        n = strip.shape[1]
        faces = strip.reshape(6, n, n, 3).astype(np.float32)
        self.levels = [faces]
        self.sizes = [n]
        while n > 1:
            om = cube_face_solid_angles(n)[None, :, :, None]
            w = faces * om
            m = n // 2
            num = w.reshape(6, m, 2, m, 2, 3).sum(axis=(2, 4))
            den = om.reshape(1, m, 2, m, 2, 1).sum(axis=(2, 4))
            faces = (num / den).astype(np.float32)
            n = m
            self.levels.append(faces)
            self.sizes.append(n)
        self.base_texel_omega = 4 * math.pi / (6 * self.sizes[0] ** 2)

    @property
    def max_lod(self):
        return len(self.levels) - 1

    def _bilinear(self, k, face, u, v):
        """Seamless bilinear lookup in level k: taps that fall outside the face are taken from
        the neighbouring face (the tap's texel centre is extended on the face plane, turned
        into a direction and mapped back), so that coarse levels blend across face edges."""
        n = self.sizes[k]
        fl = self.levels[k].reshape(-1, 3)
        x = u * n - 0.5
        y = v * n - 0.5
        x0 = np.floor(x)
        y0 = np.floor(y)
        fx = (x - x0)[:, None]
        fy = (y - y0)[:, None]
        x0 = x0.astype(np.int64)
        y0 = y0.astype(np.int64)
        out = 0.0
        for dx, dy, w in ((0, 0, (1 - fx) * (1 - fy)), (1, 0, fx * (1 - fy)),
                          (0, 1, (1 - fx) * fy), (1, 1, fx * fy)):
            tx, ty = x0 + dx, y0 + dy
            tf = face
            outside = (tx < 0) | (tx >= n) | (ty < 0) | (ty >= n)
            if np.any(outside):
                tx, ty, tf = tx.copy(), ty.copy(), face.copy()
                o = np.nonzero(outside)[0]
                d = cube_face_uv_to_dir(face[o], (tx[o] + 0.5) / n, (ty[o] + 0.5) / n)
                f2, u2, v2 = cube_dir_to_face_uv(d)
                tf[o] = f2
                tx[o] = np.clip(np.floor(u2 * n).astype(np.int64), 0, n - 1)
                ty[o] = np.clip(np.floor(v2 * n).astype(np.int64), 0, n - 1)
            out = out + fl[tf * n * n + ty * n + tx] * w
        return out

    def sample(self, d, lod) -> np.ndarray:
        """Trilinear lookup (seamless bilinear per level). d (M, 3), lod (M,)."""
        face, u, v = cube_dir_to_face_uv(d)
        lod = np.clip(np.broadcast_to(np.asarray(lod, np.float64), face.shape), 0, self.max_lod)
        out = np.zeros(face.shape + (3,), np.float64)
        l0 = np.floor(lod).astype(np.int64)
        t = lod - l0
        for k in np.unique(l0):
            sel = l0 == k
            a = self._bilinear(k, face[sel], u[sel], v[sel])
            if k < self.max_lod:
                tt = t[sel][:, None]
                b = self._bilinear(k + 1, face[sel], u[sel], v[sel])
                a = a * (1 - tt) + b * tt
            out[sel] = a
        return out


def hammersley(n: int) -> np.ndarray:
    i = np.arange(n, dtype=np.uint32)
    b = i.copy()
    b = ((b << 16) | (b >> 16)) & 0xFFFFFFFF
    b = ((b & 0x55555555) << 1) | ((b & 0xAAAAAAAA) >> 1)
    b = ((b & 0x33333333) << 2) | ((b & 0xCCCCCCCC) >> 2)
    b = ((b & 0x0F0F0F0F) << 4) | ((b & 0xF0F0F0F0) >> 4)
    b = ((b & 0x00FF00FF) << 8) | ((b & 0xFF00FF00) >> 8)
    return np.stack([(i + 0.5) / n, b.astype(np.float64) / 4294967296.0], axis=-1)


def _frame(n):
    up = np.where(np.abs(n[:, 2:3]) < 0.999, np.array([[0.0, 0.0, 1.0]]),
                  np.array([[1.0, 0.0, 0.0]]))
    t = normalize(np.cross(up, n))
    b = np.cross(n, t)
    return t, b


# the renderer's own values (src/codes.rs, through scene_schema.json's shader_constants):
# the LOD bias of the glossy prefilter's filtered lookups (Colbert & Křivánek add 1, which blurs
# narrow lobes at few samples), and the ladder's rule: mip k of glossy cube A, face F, holds the
# Phong lobe n = (F / GLOSSY_FACE_PER_ROOT_N)²
LOD_BIAS = float(_schema.shader_constant("GLOSSY_LOD_BIAS"))
GLOSSY_FACE_PER_ROOT_N = float(_schema.shader_constant("GLOSSY_FACE_PER_ROOT_N"))


def _lod(pdf, n_samples, mips: CubeMips, lod_bias: float | None = None):
    """Colbert & Křivánek 2007: lod = ½ log2(Ω_s / Ω_p) + LOD_BIAS, Ω_s = 1 / (N pdf)."""
    omega_s = 1.0 / (n_samples * np.maximum(pdf, 1e-30))
    bias = LOD_BIAS if lod_bias is None else lod_bias
    return np.clip(0.5 * np.log2(omega_s / mips.base_texel_omega) + bias, 0, mips.max_lod)


def samples_for_level(k: int, samples: int, max_samples: int = 4096, growth: int = 4) -> int:
    """Samples per texel at mip k: `samples` at levels 0 and 1, x`growth` per further level
    (at 4 the texel count falls as the samples rise, so each level costs about the same),
    capped at max(samples, max_samples)."""
    return int(min(max(samples, max_samples), samples * growth ** max(0, k - 1)))


def _convolve_samples(mips, normals, local, weight, lod, chunk=1 << 19):
    """Σ_s weight_s L(frame(n) · local_s, lod_s) / Σ_s weight_s for every normal."""
    ns = len(weight)
    out = np.zeros((len(normals), 3))
    wsum = weight.sum()
    per = max(1, chunk // ns)
    for i in range(0, len(normals), per):
        n = normals[i:i + per]
        t, b = _frame(n)
        d = (t[:, None, :] * local[None, :, 0:1] + b[:, None, :] * local[None, :, 1:2]
             + n[:, None, :] * local[None, :, 2:3]).reshape(-1, 3)
        L = mips.sample(d, np.tile(lod, len(n))).reshape(len(n), ns, 3)
        out[i:i + per] = (L * weight[None, :, None]).sum(axis=1) / wsum
    return out


SMITH_FROM = float(_schema.shader_constant("GGX_SMITH_FROM"))
SMITH_FULL = float(_schema.shader_constant("GGX_SMITH_FULL"))


def ggx_kernel(nl, roughness):
    """The prefilter's weight of a light direction l (n·l > 0) besides D(h), at perceptual
    `roughness` (src/codes.rs GGX_SMITH_FROM; docs/pbr.md, "The kernel"): n·l (Karis) for sharp
    lobes, the Smith masking G₁(l) = G(l, v = n) of glTF's height-correlated V for rough ones,
    so that D(h)·G₁ is the BRDF's own lobe at the split sum's n = v; blended between."""
    nl = np.maximum(nl, 0.0)
    g1 = 4.0 * nl * _brdf.smith_visibility(nl, 1.0, max(roughness * roughness, 1e-4))  # G(l, n)
    t = min(max((roughness - SMITH_FROM) / (SMITH_FULL - SMITH_FROM), 0.0), 1.0)
    return (1.0 - t) * nl + t * g1


def prefilter_ggx(mips: CubeMips, roughness: float, size: int, samples: int = 128,
                  lod_bias: float | None = None):
    """Split-sum GGX prefilter (N = V = R), weighted by `ggx_kernel` (n·l to Smith's G₁),
    α = roughness²; importance sampled (Hammersley) with mip-filtered samples.
    -> (6N, N, 3) strip. The GPU twin is shaders/ggx_prefilter.wgsl."""
    d, _ = GpuCube(size).texel_dirs()
    d = d.reshape(-1, 3)
    alpha = max(roughness * roughness, 1e-4)
    xi = hammersley(samples)
    phi = 2 * math.pi * xi[:, 0]
    a2 = alpha * alpha
    cos_h = np.sqrt((1 - xi[:, 1]) / (1 + (a2 - 1) * xi[:, 1]))
    sin_h = np.sqrt(np.maximum(0, 1 - cos_h ** 2))
    h = np.stack([sin_h * np.cos(phi), sin_h * np.sin(phi), cos_h], axis=-1)
    # l = reflect(-n, h) in the local frame where n = (0, 0, 1)
    local = 2 * cos_h[:, None] * h - np.array([0.0, 0.0, 1.0])
    ndotl = local[:, 2]
    keep = ndotl > 0
    D = a2 / (math.pi * ((a2 - 1) * cos_h ** 2 + 1) ** 2)
    pdf = D / 4.0  # D(h) (n·h) / (4 (v·h)) with v = n
    lod = _lod(pdf, samples, mips, lod_bias)
    out = _convolve_samples(mips, d, local[keep], ggx_kernel(ndotl[keep], roughness), lod[keep])
    return out.reshape(6 * size, size, 3).astype(np.float32)


def prefilter_phong(mips: CubeMips, shininess: float, size: int, samples: int = 128,
                    lod_bias: float | None = None):
    """Normalised Phong lobe around the reflection direction r:
    P(r) = ∫ L(ω) (s+1)/(2π) max(0, r·ω)^s dω; importance sampled with mip-filtered samples."""
    d, _ = GpuCube(size).texel_dirs()
    d = d.reshape(-1, 3)
    s = float(shininess)
    xi = hammersley(samples)
    phi = 2 * math.pi * xi[:, 0]
    cos_t = (1 - xi[:, 1]) ** (1.0 / (s + 1))
    sin_t = np.sqrt(np.maximum(0, 1 - cos_t ** 2))
    local = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=-1)
    pdf = (s + 1) / (2 * math.pi) * cos_t ** s
    lod = _lod(pdf, samples, mips, lod_bias)
    out = _convolve_samples(mips, d, local, np.ones(samples), lod)
    return out.reshape(6 * size, size, 3).astype(np.float32)


def phong_lobe_bruteforce(probe_or_texels, shininess, dirs, chunk_out: int = 256,
                          chunk_src: int = 65536):
    """Exact (to the texels) normalised Phong lobe convolution about each direction r of
    `dirs` (M, 3): Σ_i L_i Ω_i (s+1)/(2π) max(0, r·d_i)^s over every source texel i, each a
    small area light of its solid angle. -> (M, 3) float64."""
    s = float(shininess)
    dirs = np.asarray(dirs, dtype=np.float64).reshape(-1, 3)
    if isinstance(probe_or_texels, Probe):
        if probe_or_texels.constant is not None:   # uniform: the lobe integrates to 1
            return np.broadcast_to(probe_or_texels.constant, (len(dirs), 3)).astype(np.float64)
        d, om, rad = probe_or_texels.texels()
    else:
        d, om, rad = probe_or_texels
    D = np.ascontiguousarray(d, dtype=np.float32)
    W = np.ascontiguousarray(rad * om[:, None], dtype=np.float32)
    R = dirs.astype(np.float32)
    out = np.zeros((len(R), 3))
    for i in range(0, len(R), chunk_out):
        acc = np.zeros((min(chunk_out, len(R) - i), 3))
        for j in range(0, len(D), chunk_src):
            C = R[i:i + chunk_out] @ D[j:j + chunk_src].T
            np.maximum(C, 0, out=C)
            np.power(C, np.float32(s), out=C)
            acc += C @ W[j:j + chunk_src]
        out[i:i + chunk_out] = (s + 1) / (2 * math.pi) * acc
    return out


def ggx_bruteforce(probe_or_texels, roughness, dirs, chunk=2048, kernel=None):
    """Exact (to the texels) N=V=R GGX prefilter: Σ L D(h) w(l) Ω / Σ D(h) w(l) Ω, w =
    `ggx_kernel`, for tests; the weights are the importance-sampling estimator's expectation
    (D(h)/(4 v·h) · w(l)). `kernel(nl, roughness)` replaces w (experiments: scripts/split_sum_lookup.py)."""
    if isinstance(probe_or_texels, Probe):
        d, om, rad = probe_or_texels.texels()
    else:
        d, om, rad = probe_or_texels
    a2 = max(roughness ** 2, 1e-4) ** 2
    out = np.zeros((len(dirs), 3))
    for i in range(0, len(dirs), chunk):
        nl = dirs[i:i + chunk] @ d.T                     # n·l
        ok = nl > 0
        nh2 = np.clip((1 + nl) / 2, 0, 1)                # (n·h)² with h = (n + l)/|n + l|
        D = a2 / (math.pi * ((a2 - 1) * nh2 + 1) ** 2)
        vh = np.sqrt(nh2)
        g = (kernel or ggx_kernel)(nl, roughness)
        w = np.where(ok, D * nh2 ** 0.5 / (4 * np.maximum(vh, 1e-9)) * g, 0) * om[None, :]
        out[i:i + chunk] = (w @ rad) / np.maximum(w.sum(axis=1), 1e-300)[:, None]
    return out


# --------------------------------------------------------------------------------------------
# the prefilter command
# --------------------------------------------------------------------------------------------

def _sha256(path):
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            for blk in iter(lambda: f.read(1 << 20), b""):
                h.update(blk)
    except OSError:
        return None
    return h.hexdigest()


def _pow2_near(x):
    return 1 << max(0, int(round(math.log2(max(1.0, x)))))


def _gpu_module():
    """The `ibl` module's GPU prefilter (src/ibl/ladder.rs), or None where it is not built."""
    try:
        import ibl as mod
    except ImportError:
        return None
    return mod if hasattr(mod, "prefilter") else None


def run_prefilter(probe: Probe, out_dir, sh_order: int = 2, window: str = "none",
                  irradiance_size: int = 32, spec_size: int = 128, spec_levels: int = 6,
                  samples: int = 128, base_size: int | None = None, phong=None, ggx=None,
                  lod_bias: float | None = None, device: str = "auto", sample_growth: int = 4,
                  lobes=("phong", "ggx"), log=print) -> dict:
    """Write the folder. `device`: "gpu" runs the renderer's own prefilters through the `ibl`
    module, "cpu" their numpy twins here, "auto" the GPU where the module is built and no
    `lod_bias` other than the shaders' is asked. `sample_growth`: samples ×this a mip beyond
    mip 1 (1: the same count at every mip, as cmgen). `lobes`: which specular ladders."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ToolError(f"{out}: cannot create folder: {exc.strerror or exc}") from None
    if not 8 <= irradiance_size <= 64:
        raise ToolError(f"--irradiance-size must be in 8..64, got {irradiance_size}")
    if spec_size < 1 or spec_levels < 1 or (spec_size >> (spec_levels - 1)) < 1:
        raise ToolError(f"--spec-size {spec_size} cannot hold {spec_levels} mip levels")
    if not 1 <= samples <= 65536:
        raise ToolError(f"--samples must be in 1..65536, got {samples}")
    if sample_growth not in (1, 2, 4):
        raise ToolError(f"--sample-growth must be 1, 2 or 4, got {sample_growth}")
    unknown = set(lobes) - {"phong", "ggx"}
    if unknown or not lobes:
        raise ToolError(f"--lobes must name phong and/or ggx, got {','.join(lobes) or 'nothing'}")
    if device not in ("auto", "gpu", "cpu"):
        raise ToolError(f"--device must be auto, gpu or cpu, got {device}")
    gpu = None
    if device != "cpu" and (lod_bias is None or lod_bias == LOD_BIAS):
        gpu = _gpu_module()
    if device == "gpu" and gpu is None:
        raise ToolError("--device gpu needs the `ibl` module (docs/python.md) and no --lod-bias "
                        "other than the shaders'")
    timings = {}
    source = {"path": str(probe.path) if probe.path else None, "layout": probe.name,
              "width": probe.layout.W, "height": probe.layout.H}
    if probe.path and Path(str(probe.path)).is_file():
        source["sha256"] = _sha256(probe.path)

    # 1. SH
    t = time.perf_counter()
    raw = shm.project_probe(probe, sh_order)
    wdesc = None
    coeffs = raw
    if window and window != "none":
        if window == "auto":
            kind, width, w = shm.auto_window(raw, "hann")
        else:
            kind, width = window, float(sh_order + 1)
            w = shm.window_weights(kind, sh_order, width)
        coeffs = raw * w[shm.band_of_index(sh_order)][:, None]
        wdesc = {"requested": window, "type": kind, "width": width,
                 "band_weights": [float(v) for v in w],
                 "definition": "hann: w_l = ½(1+cos(π l/width)); lanczos: w_l = sinc(l/width); "
                               "coefficients below are already multiplied by w_l"}
    shj = shm.sh_json(coeffs, window=wdesc, source=source,
                      unwindowed=raw if wdesc is not None else None)
    (out / "sh.json").write_text(json.dumps(shj, indent=1))
    timings["sh"] = time.perf_counter() - t
    log(f"sh: order {sh_order}{' window ' + str(wdesc['type']) if wdesc else ''} "
        f"({timings['sh']:.2f} s)")

    m = len(probe.layout.solid_angles()[probe.valid])
    if base_size is None:
        base_size = min(512, max(spec_size, _pow2_near(math.sqrt(m / 6.0))))
    sizes = [spec_size >> k for k in range(spec_levels)]
    if phong is None:
        # the renderer's glossy cube A (src/ibl/glossy.rs): mip k of face F holds n = (F/4)²
        phong = [float((n / GLOSSY_FACE_PER_ROOT_N) ** 2) for n in sizes]
    if ggx is None:
        ggx = [k / max(1, spec_levels - 1) for k in range(spec_levels)]
    if len(phong) != spec_levels or len(ggx) != spec_levels:
        raise ToolError(f"--phong/--ggx lists must have {spec_levels} entries (one per mip)")
    if any(not 0 <= r <= 1 for r in ggx) or any(not 0 <= s < 1e7 for s in phong):
        raise ToolError("--ggx roughness must be in 0..1 and --phong shininess in 0..1e7")
    counts = [samples_for_level(k, samples, growth=sample_growth) for k in range(spec_levels)]
    # (lobe, parameter, face, samples) of every specular level, Phong ladder first
    plan = [("phong", s, n, ns) for n, s, ns in zip(sizes, phong, counts) if "phong" in lobes]
    plan += [("mirror", 0.0, n, 0) if r <= 0 else ("ggx", r, n, ns)
             for n, r, ns in zip(sizes, ggx, counts) if "ggx" in lobes]

    # 2. irradiance and 3. the specular ladders
    if gpu is not None:
        t = time.perf_counter()
        imgs, irr = gpu.prefilter(probe.image, probe.name, plan, base_size, irradiance_size,
                                  probe.rotation_y_deg, probe.intensity)
        timings["gpu"] = time.perf_counter() - t
        log(f"gpu: irradiance {irradiance_size}², base cube {base_size}², {len(plan)} "
            f"specular levels ({timings['gpu']:.2f} s)")
        irr_method = ("brute-force cosine convolution, on the GPU, over the 32² level of the "
                      "radiance cube (exact solid angles; src/ibl/irradiance.rs)")
    else:
        t = time.perf_counter()
        irr = irradiance_cube(probe, irradiance_size)
        timings["irradiance"] = time.perf_counter() - t
        log(f"irradiance: {irradiance_size}² brute force ({timings['irradiance']:.2f} s)")
        irr_method = ("brute-force cosine convolution over every source texel with its exact "
                      "solid angle")
        t = time.perf_counter()
        base = resample(probe, GpuCube(base_size))
        mips = CubeMips(base)
        timings["base_cube"] = time.perf_counter() - t
        log(f"base cube: {base_size}² ({timings['base_cube']:.2f} s)")
        imgs = []
        for lobe, par, n, ns in plan:
            t = time.perf_counter()
            if lobe == "phong":
                imgs.append(prefilter_phong(mips, par, n, ns, lod_bias))
            elif lobe == "ggx":
                imgs.append(prefilter_ggx(mips, par, n, ns, lod_bias))
            else:   # the radiance itself, from the probe (as the GPU's probe_to_cube)
                imgs.append(resample(probe, GpuCube(n)))
            key = "specular_phong" if lobe == "phong" else "specular_ggx"
            timings[key] = timings.get(key, 0.0) + time.perf_counter() - t
        for key in ("specular_phong", "specular_ggx"):
            if key in timings:
                log(f"{key.replace('_', ' ')}: {len(sizes)} mips ({timings[key]:.2f} s)")
    pio.write_exr(out / "irradiance.exr", np.asarray(irr, np.float32), attrs={"ibl_layout": "cube"})
    phong_mips, ggx_mips = [], []
    for (lobe, par, n, ns), img in zip(plan, imgs):
        k = sizes.index(n)
        name = f"specular_{'phong' if lobe == 'phong' else 'ggx'}_{k}.exr"
        pio.write_exr(out / name, np.asarray(img, np.float32), attrs={"ibl_layout": "cube"})
        if lobe == "phong":
            phong_mips.append({"level": k, "file": name, "size": n, "shininess": par,
                               "samples": ns})
        else:
            ggx_mips.append({"level": k, "file": name, "size": n, "roughness": par,
                             "alpha": par * par, "samples": ns})
    on = "on the GPU (the renderer's shaders, src/ibl/ladder.rs)" if gpu else "in numpy"
    bias = LOD_BIAS if lod_bias is None else lod_bias
    manifest = {
        "format": FORMAT_NAME, "version": FORMAT_VERSION,
        "source": source,
        "cube_layout": STRIP_DESC,
        "pixel_format": "OpenEXR, float32 channels R, G, B, linear",
        "transform_applied": {"intensity": probe.intensity,
                              "rotation_y_deg": probe.rotation_y_deg},
        "sh": {"file": "sh.json", "order": sh_order,
               "window": (wdesc or {}).get("type", "none")},
        "irradiance": {"file": "irradiance.exr", "size": irradiance_size, "layout": "cube",
                       "quantity": "irradiance E(n) (not divided by π); diffuse radiance = "
                                   "albedo · E / π",
                       "method": irr_method},
        "specular_phong": {"layout": "cube", "lobe": "normalised Phong around the reflection "
                           "vector r: (s+1)/(2π) max(0, r·ω)^s",
                           "method": f"importance sampling (Hammersley), mip-filtered "
                                     f"samples (Colbert & Křivánek 2007, lod bias {bias:g}), {on}",
                           "mips": phong_mips},
        "specular_ggx": {"layout": "cube", "lobe": "GGX/Trowbridge-Reitz, split-sum with "
                         f"N = V = R, weighted by N·L up to roughness {SMITH_FROM:g}, blended "
                         f"to Smith's G1(L) at {SMITH_FULL:g}, α = roughness²",
                         "method": f"importance sampling, mip-filtered samples "
                                   f"(Colbert & Křivánek 2007, lod bias {bias:g}), {on}; "
                                   "roughness 0 is the resampled radiance", "mips": ggx_mips},
        "device": "gpu" if gpu else "cpu",
        "base_cube_size": base_size,
        "timings_s": {k: round(v, 3) for k, v in timings.items()},
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return manifest


# --------------------------------------------------------------------------------------------
# SH irradiance error against the brute force (the table in docs/pytools.md)
# --------------------------------------------------------------------------------------------

def sh_irradiance_error(probe: Probe, order: int = 2, window: str = "none",
                        grid=(256, 128)) -> dict:
    """MSE of E/π per channel between the order-N SH irradiance and the brute-force
    convolution, over the texel centres of a grid[0] x grid[1] lat-long image."""
    from .layouts import LatLong
    d, _ = LatLong(*grid).texel_dirs()
    d = d.reshape(-1, 3)
    eb = irradiance_bruteforce(probe, d) / math.pi
    c = shm.project_probe(probe, order)
    w = None
    kind, width = "none", None
    if window == "auto":
        kind, width, w = shm.auto_window(c, "hann")
    elif window not in (None, "none"):
        kind, width = window, float(order + 1)
        w = shm.window_weights(window, order, width)
    es = shm.irradiance_from_sh(c, d, w) / math.pi
    mse = ((es - eb) ** 2).mean(axis=0)
    return {"order": order, "window": kind, "window_width": width,
            "mse_per_channel": [float(x) for x in mse], "mse_mean": float(mse.mean()),
            "relative_mse": float((mse / (eb ** 2).mean(axis=0)).mean()),
            "mean_E_over_pi": [float(x) for x in eb.mean(axis=0)],
            "min_sh_E_over_pi": float(es.min()), "min_bf_E_over_pi": float(eb.min())}


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def _floats(s):
    try:
        return [float(x) for x in s.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {s!r}") from None


def cmd_irradiance_error(a):
    rows = []
    print("| probe | SH order | window | MSE R | MSE G | MSE B | mean | relative MSE |")
    print("|---|---|---|---|---|---|---|---|")
    for p in a.probes:
        r = sh_irradiance_error(load_probe(p, a.layout), a.sh_order, a.window,
                                (2 * a.grid, a.grid))
        r["probe"] = str(p)
        rows.append(r)
        m = r["mse_per_channel"]
        print(f"| {Path(p).name} | {a.sh_order} | {r['window']} | {m[0]:.3g} | {m[1]:.3g} | "
              f"{m[2]:.3g} | {r['mse_mean']:.3g} | {r['relative_mse']:.3g} |", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


def cmd_prefilter(a):
    p = load_probe(a.probe, a.layout)
    m = run_prefilter(p, a.out, sh_order=a.sh_order, window=a.window,
                      irradiance_size=a.irradiance_size, spec_size=a.spec_size,
                      spec_levels=a.spec_levels, samples=a.samples, base_size=a.base_size,
                      phong=a.phong, ggx=a.ggx, lod_bias=a.lod_bias, device=a.device,
                      sample_growth=a.sample_growth, lobes=tuple(a.lobes.split(",")),
                      log=cli.log)
    cli.log(f"wrote {a.out}/manifest.json; timings (s): " +
            ", ".join(f"{k} {v:.2f}" for k, v in m["timings_s"].items()))
    return 0


def add_arguments(sub):
    """The irradiance-error and prefilter subcommands of `python -m pytools`."""
    s = sub.add_parser("irradiance-error", help="MSE of E/π per channel of the SH irradiance "
                       "against the brute-force convolution over a lat-long grid "
                       "(markdown table)")
    s.add_argument("probes", nargs="+")
    s.add_argument("--sh-order", type=int, default=2)
    s.add_argument("--window", choices=("none", "hann", "lanczos", "auto"), default="none")
    s.add_argument("--grid", type=int, default=128,
                   help="grid height H (the grid is 2H x H texel centres; default 128)")
    s.add_argument("--layout", help=LAYOUT_HELP)
    s.add_argument("--json", help="also write the rows as JSON")
    s.set_defaults(fn=cmd_irradiance_error)

    s = sub.add_parser("prefilter", help="write a static prefiltered probe folder: sh.json, "
                       "irradiance.exr (brute force), specular Phong/GGX mips, manifest.json")
    s.add_argument("probe")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--layout", help=LAYOUT_HELP)
    s.add_argument("--sh-order", type=int, default=2, help="SH order (default 2: 9 coefficients)")
    s.add_argument("--window", choices=("none", "hann", "lanczos", "auto"), default="none",
                   help="SH windowing; hann/lanczos use width order+1; auto: the weakest Hann "
                        "window that keeps the SH irradiance non-negative everywhere")
    s.add_argument("--irradiance-size", type=int, default=32,
                   help="face size of the brute-force irradiance cube, 8..64 (default 32)")
    s.add_argument("--spec-size", type=int, default=128, help="face size of specular mip 0")
    s.add_argument("--spec-levels", type=int, default=6, help="number of specular mips")
    s.add_argument("--lod-bias", type=float, default=None,
                   help="source mips added to Colbert & Křivánek's level (default 0, the "
                        "renderer's; they use 1)")
    s.add_argument("--samples", type=int, default=128,
                   help="importance samples per texel at mips 0-1 (x4 per further mip, max 4096)")
    s.add_argument("--base-size", type=int, default=None,
                   help="face size of the radiance cube the specular filters sample "
                        "(default: matched to the probe's resolution, max 512)")
    s.add_argument("--phong", type=_floats, default=None,
                   help="Phong shininess per mip, comma-separated (default 4^(levels-k))")
    s.add_argument("--ggx", type=_floats, default=None,
                   help="GGX roughness per mip, comma-separated (default k/(levels-1))")
    s.add_argument("--device", choices=("auto", "gpu", "cpu"), default="auto",
                   help="gpu: the renderer's prefilter shaders through the `ibl` module; cpu: "
                        "their numpy twins; auto (default): gpu where the module is built")
    s.add_argument("--sample-growth", type=int, choices=(1, 2, 4), default=4,
                   help="samples x this per mip beyond mip 1 (default 4; 1: the same count at "
                        "every mip)")
    s.add_argument("--lobes", default="phong,ggx",
                   help="specular ladders to write: phong, ggx or both (default phong,ggx)")
    s.set_defaults(fn=cmd_prefilter)
