"""A textured glTF material as a Mitsuba 3 BSDF, for the path-traced reference
(reference.mitsuba_scene_dict; docs/pbr.md, "Against a path tracer").

What the renderer reads from a glTF material (docs/pbr.md, "Textures") and how it reaches
Mitsuba here:
- base colour: factor × sRGB-decoded texture → principled `base_color` (a linear bitmap);
- metallic-roughness: B × metallicFactor → `metallic`, G × roughnessFactor → `roughness`
  (Mitsuba's principled squares the roughness into α as glTF does);
- normal: the tangent-space map with `scale` applied → a `normalmap` around the BSDF. Mitsuba
  builds the tangent frame from ∂p/∂u with the bitangent n × t, glTF's frame for w = +1 (the
  renderer's generated MikkTSpace tangents agree with it where the UV layout is not mirrored);
- emissive: factor × strength × sRGB-decoded texture → an `area` emitter on the mesh;
- alpha: MASK (alpha ≥ cutoff) and BLEND (alpha as coverage, which is what a path tracer's
  blending is) → a `mask` with the opacity;
- occlusion: not used — the path tracer shadows the surface itself (that is what the
  renderer's occlusion texture approximates);
- KHR_texture_transform → the bitmap's `to_uv`; the samplers' wrap modes → `wrap_mode`
  (filtering is bilinear, and many samples a pixel average what mipmaps would).
Every texture of one material must read the same TEXCOORD set (a PLY holds one)."""
from __future__ import annotations

import base64
import io
import math
from pathlib import Path

import numpy as np

from .io import ToolError

_WRAP = {10497: "repeat", 33648: "mirror", 33071: "clamp"}


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _image_bytes(g: dict, index: int) -> bytes:
    js, path = g["json"], Path(g["path"])
    try:
        im = js["images"][index]
    except (KeyError, IndexError, TypeError):
        raise ToolError(f"{path}: image {index} does not exist") from None
    if "bufferView" in im:
        bv = js["bufferViews"][im["bufferView"]]
        off = bv.get("byteOffset", 0)
        return g["bin"][off:off + bv["byteLength"]]
    uri = im.get("uri", "")
    if uri.startswith("data:"):
        return base64.b64decode(uri.split(";base64,", 1)[1])
    from . import io as pio
    return pio.read_input(path.parent / uri.replace("%20", " "), "an image")


def decode(g: dict, index: int) -> np.ndarray:
    """Image `index` of the file as floats in [0, 1], (H, W, 4) RGBA (cached per file)."""
    cache = g.setdefault("_decoded", {})
    if index not in cache:
        from PIL import Image
        try:
            im = Image.open(io.BytesIO(_image_bytes(g, index)))
            cache[index] = np.asarray(im.convert("RGBA"), dtype=np.float32) / 255.0
        except ToolError:
            raise
        except Exception as exc:   # PIL raises many kinds for a damaged image
            raise ToolError(f"{g['path']}: image {index} cannot be decoded ({exc})") from None
    return cache[index]


def _transform(info: dict):
    """KHR_texture_transform as a 3×3 uv matrix (T · R · S, glTF's order), or None."""
    t = info.get("extensions", {}).get("KHR_texture_transform")
    if not t:
        return None
    ox, oy = t.get("offset", [0.0, 0.0])
    r = float(t.get("rotation", 0.0))
    sx, sy = t.get("scale", [1.0, 1.0])
    T = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]], float)
    R = np.array([[math.cos(r), math.sin(r), 0], [-math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return T @ R @ np.diag([sx, sy, 1.0])


class _Textures:
    def __init__(self, mat, mesh):
        self.g, self.mat = mesh.gltf, mat
        self.texcoord = None

    def info(self, key: str, where: dict):
        info = where.get(key)
        if not info:
            return None
        tc = info.get("extensions", {}).get("KHR_texture_transform", {}).get(
            "texCoord", info.get("texCoord", 0))
        if tc not in (0, 1):
            raise ToolError(f"{self.g['path']}: material {self.mat.name!r}: {key} reads "
                            f"TEXCOORD_{tc} (the reference has TEXCOORD_0 and _1)")
        if self.texcoord not in (None, tc):
            raise ToolError(f"{self.g['path']}: material {self.mat.name!r} reads two texture "
                            "coordinate sets (the Mitsuba reference takes one per material)")
        self.texcoord = tc
        return info

    def image(self, info: dict) -> np.ndarray:
        js = self.g["json"]
        try:
            tex = js["textures"][info["index"]]
        except (KeyError, IndexError, TypeError):
            raise ToolError(f"{self.g['path']}: material {self.mat.name!r}: texture "
                            f"{info.get('index')!r} does not exist") from None
        if "source" not in tex:
            raise ToolError(f"{self.g['path']}: texture {info['index']} has no PNG or JPEG "
                            "source the reference can read")
        return decode(self.g, tex["source"])

    def bitmap(self, info: dict, data: np.ndarray) -> dict:
        import mitsuba as mi
        js = self.g["json"]
        sampler = js.get("samplers", [{}])[js["textures"][info["index"]].get("sampler", 0)] \
            if "sampler" in js["textures"][info["index"]] else {}
        wrap_s = _WRAP.get(sampler.get("wrapS", 10497), "repeat")
        d = {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(data, dtype=np.float32)),
             "raw": True, "filter_type": "bilinear", "wrap_mode": wrap_s}
        m = _transform(info)
        if m is not None:
            d["to_uv"] = mi.ScalarTransform3f(m.tolist())
        return d


def mitsuba_material(mat, mesh) -> dict:
    """{"bsdf": dict, "emitter": dict (only where it emits), "texcoord": 0 or 1}."""
    g = mat.gltf or {}
    pbr = g.get("pbrMetallicRoughness", {})
    t = _Textures(mat, mesh)
    base = np.asarray(pbr.get("baseColorFactor", [1, 1, 1, 1]), float)
    alpha_mode = g.get("alphaMode", "OPAQUE")
    bsdf = {"type": "principled", "metallic": float(mat.metallic),
            "roughness": float(mat.roughness),
            "specular": 0.5 * ((mat.ior - 1) / (mat.ior + 1)) ** 2 / 0.04}
    opacity = None
    info = t.info("baseColorTexture", pbr)
    if info:
        im = t.image(info)
        rgb = srgb_to_linear(im[..., :3]) * np.clip(base[:3], 0, 1)
        bsdf["base_color"] = t.bitmap(info, rgb)
        opacity = (t.bitmap(info, (im[..., 3:4] * base[3]) if alpha_mode == "BLEND"
                   else (im[..., 3:4] * base[3] >= g.get("alphaCutoff", 0.5)).astype(np.float32))
                   if alpha_mode in ("MASK", "BLEND") else None)
    else:
        bsdf["base_color"] = {"type": "rgb", "value": [float(x) for x in mat.base_color]}
        if alpha_mode == "BLEND":
            opacity = {"type": "uniform", "value": float(np.clip(base[3], 0, 1))}
        elif alpha_mode == "MASK" and base[3] < g.get("alphaCutoff", 0.5):
            opacity = {"type": "uniform", "value": 0.0}
    info = t.info("metallicRoughnessTexture", pbr)
    if info:
        im = t.image(info)
        bsdf["metallic"] = t.bitmap(info, im[..., 2:3] * float(mat.metallic))
        bsdf["roughness"] = t.bitmap(info, im[..., 1:2] * float(mat.roughness))
    out = bsdf
    info = t.info("normalTexture", g)
    if info:
        n = t.image(info)[..., :3] * 2.0 - 1.0
        n[..., :2] *= float(info.get("scale", 1.0))
        n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-6)
        out = {"type": "normalmap", "normalmap": t.bitmap(info, n * 0.5 + 0.5), "bsdf": out}
    out = {"type": "twosided", "bsdf": out}
    if opacity is not None:
        out = {"type": "mask", "opacity": opacity, "bsdf": out}
    res = {"bsdf": out}
    em = np.asarray(mat.emissive, float)
    if np.max(em) > 0:
        info = t.info("emissiveTexture", g)
        if info:
            rgb = srgb_to_linear(t.image(info)[..., :3]) * em
            res["emitter"] = {"type": "area", "radiance": t.bitmap(info, rgb)}
        else:
            res["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": em.tolist()}}
    t.info("occlusionTexture", g)   # checked for its texture coordinates; not used (above)
    res["texcoord"] = t.texcoord or 0
    return res
