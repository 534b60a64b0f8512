"""The renderer's TOML scene format (read with tomllib), the camera and glTF (.glb) meshes."""
from __future__ import annotations

import json
import math
import struct
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .io import ToolError, limit, read_input
from .layouts import normalize, rot_y
from .probe import Probe, load_probe
from .schema import resolve, resolve_table


@dataclass
class Camera:
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov_y_deg: float
    width: int
    height: int
    near: float = 0.05
    far: float = 1000.0
    ortho_half_height: float | None = None   # a glTF orthographic camera's ymag

    def basis(self):
        """GL-style look-at: forward f, right r, true up u."""
        f = normalize(self.look_at - self.position)
        r = np.cross(f, self.up)
        if np.linalg.norm(r) < 1e-12:
            raise ToolError("camera: up is parallel to the view direction")
        r = normalize(r)
        u = np.cross(r, f)
        return f, r, u

    def rays(self, aa: int = 1):
        """Ray directions (H, W, aa*aa, 3) through stratified sub-pixel points (aa = 1: the
        pixel centre). Pixel (i, j), row 0 on top. Perspective only: the references trace from
        one eye."""
        if self.ortho_half_height is not None:
            raise ToolError("camera: the references trace perspective cameras only (this one is "
                            "a glTF orthographic camera)")
        f, r, u = self.basis()
        th = math.tan(math.radians(self.fov_y_deg) / 2)
        aspect = self.width / self.height
        off = (np.arange(aa) + 0.5) / aa
        oy, ox = np.meshgrid(off, off, indexing="ij")
        ox, oy = ox.reshape(-1), oy.reshape(-1)
        i = np.arange(self.width)[None, :, None] + ox[None, None, :]
        j = np.arange(self.height)[:, None, None] + oy[None, None, :]
        sx = (2 * i / self.width - 1) * th * aspect
        sy = (1 - 2 * j / self.height) * th
        sx, sy = np.broadcast_arrays(sx, sy)
        d = f + sx[..., None] * r + sy[..., None] * u
        return normalize(d)


@dataclass
class Material:
    name: str
    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    shininess: float
    reflectivity: float
    lighting: str
    shading: str
    reflection_shininess: float | None = None   # None: a perfect mirror (docs/glossy.md)
    reflection_tint: np.ndarray = field(default_factory=lambda: np.ones(3))
    # lighting "pbr" (docs/pbr.md): glTF 2.0 metallic-roughness
    base_color: np.ndarray = field(default_factory=lambda: np.ones(3))
    metallic: float = 0.0
    roughness: float = 0.5
    ior: float = 1.5
    emissive: np.ndarray = field(default_factory=lambda: np.zeros(3))
    gltf: dict | None = None   # a glTF material: its JSON (textures: reference.gltf_bsdf)


@dataclass
class Obj:
    shape: str
    material: Material
    center: np.ndarray | None = None
    radius: float = 1.0
    normal: np.ndarray | None = None
    size: float = 1.0
    path: Path | None = None
    matrix: np.ndarray | None = None     # gltf: object-to-world 4x4
    mesh: Mesh | None = None
    source: int = -1                     # index of its [[objects]] entry (a glTF entry gives
                                         # one Obj per material)


@dataclass
class Light:
    kind: str
    color: np.ndarray
    position: np.ndarray | None = None
    direction: np.ndarray | None = None
    attenuation: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))


@dataclass
class ProbeSpec:
    path: Path | None
    layout: str | None
    intensity: float
    rotation_y_deg: float
    color: np.ndarray | None
    faces: list | None = None

    def load(self) -> Probe:
        if self.color is not None:
            return Probe.constant(self.color, intensity=self.intensity)
        if self.faces is not None:
            from . import io as pio
            imgs = [pio.read_image(f) for f in self.faces]
            n = imgs[0].shape[0]
            for f, im in zip(self.faces, imgs):
                if im.shape[:2] != (n, n):
                    raise ToolError(f"{f}: face must be {n}x{n}, got {im.shape[1]}x{im.shape[0]}")
            return Probe(np.concatenate(imgs, axis=0), "faces", path=self.faces[0],
                         rotation_y_deg=self.rotation_y_deg, intensity=self.intensity)
        return load_probe(self.path, self.layout, rotation_y_deg=self.rotation_y_deg,
                          intensity=self.intensity)


@dataclass
class Scene:
    path: Path
    camera: Camera
    probe: ProbeSpec
    materials: dict
    objects: list
    lights: list = field(default_factory=list)
    ambient: np.ndarray = field(default_factory=lambda: np.ones(3))   # [ambient] color: c_amb
    diffuse_ibl: bool = True        # [render] diffuse != "none" (every image-based diffuse
                                    # method approximates the same exact irradiance E(n))
    background: bool = True         # [render] background
    data: dict | None = None        # the file as schema.resolve completed it

    def ambient_color(self):
        return self.ambient


def gltf_material(g: dict, name: str) -> Material:
    """docs/scene-format.md: a glTF metallic-roughness material as the renderer reads it
    (src/scene/gltf_material.rs convert_material): lighting "pbr" with the file's factors
    (emissive × KHR_materials_emissive_strength, KHR_materials_ior); its textures stay in
    `gltf` (the material's JSON), read by the Mitsuba reference (reference.gltf_bsdf). The
    Phong-era fields (diffuse, specular, shininess, reflectivity) carry the factors' closest
    Phong reading, for the brute-force path, which has no microfacet model."""
    g = g or {}
    pbr = g.get("pbrMetallicRoughness", {})
    b = np.clip(np.asarray(pbr.get("baseColorFactor", [1, 1, 1, 1]), float)[:3], 0, 1)
    m = float(np.clip(pbr.get("metallicFactor", 1.0), 0, 1))
    r = float(np.clip(pbr.get("roughnessFactor", 1.0), 0, 1))
    ext = g.get("extensions", {})
    strength = float(ext.get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0))
    ior = float(np.clip(ext.get("KHR_materials_ior", {}).get("ior", 1.5), 1.0, 5.0))
    a = max(r * r, 1e-6)
    return Material(name=name, ambient=np.zeros(3), diffuse=b * (1 - m),
                    specular=0.04 * (1 - m) + b * m,
                    shininess=float(np.clip(2 / (a * a) - 2, 1, 10000)),
                    reflectivity=m, lighting="pbr", shading="phong",
                    reflection_shininess=float(np.clip(0.5 / (a * a) - 0.5, 0, 1e6)) if r > 0 else None,
                    reflection_tint=b.copy(), base_color=b.copy(), metallic=m, roughness=r, ior=ior,
                    emissive=np.maximum(np.asarray(g.get("emissiveFactor", [0, 0, 0]), float), 0)
                    * strength, gltf=g)


def euler_xyz_deg(r) -> np.ndarray:
    """rotation_deg = [rx, ry, rz] in degrees, applied about X, then Y, then Z (R = Rz Ry Rx)."""
    rx, ry, rz = (math.radians(a) for a in r)
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), \
        math.cos(rz), math.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _material(m: dict) -> Material:
    return Material(name=m["name"], ambient=np.array(m["ambient"]), diffuse=np.array(m["diffuse"]),
                    specular=np.array(m["specular"]), shininess=m["shininess"],
                    reflectivity=m["reflectivity"], lighting=m["lighting"], shading=m["shading"],
                    reflection_shininess=m.get("reflection_shininess"),
                    reflection_tint=np.array(m.get("reflection_tint", [1.0, 1.0, 1.0])),
                    base_color=np.array(m.get("base_color", [1.0, 1.0, 1.0])),
                    metallic=m.get("metallic", 0.0), roughness=m.get("roughness", 0.5),
                    ior=m.get("ior", 1.5), emissive=np.array(m.get("emissive", [0.0, 0.0, 0.0])))


def load_scene(path) -> Scene:
    """Read a renderer scene file: checked and completed by schema.resolve (the renderer's
    schema and rules; ToolError naming the key), then built into the dataclasses; glTF
    objects are loaded (one Obj per glTF material)."""
    raw = read_input(path, "a scene file", "text_bytes")
    path = Path(path)
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ToolError(f"{path}: not valid UTF-8") from None
    except tomllib.TOMLDecodeError as exc:
        raise ToolError(f"{path}: not valid TOML: {exc}") from None
    d = resolve(data, path)
    c = d["camera"]
    camera = Camera(position=np.array(c.get("position", [0.0, 0.0, 1.0]), dtype=float),
                    look_at=np.array(c.get("look_at", [0.0, 0.0, 0.0]), dtype=float),
                    up=np.array(c["up"]), fov_y_deg=c["fov_y_deg"], width=c["width"],
                    height=c["height"], near=c.get("near", 0.05), far=c.get("far", 1000.0))
    pr = d.get("probe")
    if pr is None:   # no probe: a black environment
        pr = resolve_table("probe", {"color": [0.0, 0.0, 0.0]})
    probe = ProbeSpec(path=Path(pr["path"]) if "path" in pr else None, layout=pr.get("layout"),
                      intensity=pr["intensity"], rotation_y_deg=pr["rotation_y_deg"],
                      color=np.array(pr["color"]) if "color" in pr else None,
                      faces=[Path(f) for f in pr["faces"]] if "faces" in pr else None)
    mats = {m["name"]: _material(m) for m in d["materials"]}
    objs, cameras = [], []
    for k, o in enumerate(d["objects"]):
        shape = o["shape"]
        mat = mats.get(o.get("material"))
        if shape == "sphere":
            objs.append(Obj("sphere", mat, center=np.array(o["center"]), radius=o["radius"], source=k))
        elif shape == "plane":
            objs.append(Obj("plane", mat, center=np.array(o["center"]), normal=np.array(o["normal"]),
                            size=o["size"], source=k))
        else:   # gltf
            M = np.eye(4)
            M[:3, :3] = euler_xyz_deg(o["rotation_deg"]) @ np.diag(o["scale"])
            M[:3, 3] = o["translation"]
            gpath = Path(o["path"])
            mesh = load_glb(gpath, M)
            cameras += mesh.cameras
            overrides = o.get("material_overrides", {})
            label = o.get("name") or gpath.stem
            for gi in np.unique(mesh.face_material):
                sub = mesh.subset(mesh.face_material == gi)
                if mat is not None:
                    m_ = mat
                else:
                    g = mesh.materials[gi] if gi >= 0 else {}
                    gname = (g or {}).get("name")
                    if gname in overrides:
                        m_ = mats[overrides[gname]]
                    else:
                        m_ = gltf_material(g, f"{label}/{gname or ('default' if gi < 0 else gi)}")
                objs.append(Obj("gltf", m_, path=gpath, matrix=M, mesh=sub, source=k))
    place_camera(camera, c, data.get("camera", {}), objs, cameras, path)
    lights = []
    for li in d["lights"]:
        col = np.array(li["color"]) * li["intensity"]
        if li["kind"] == "point":
            lights.append(Light("point", col, position=np.array(li["position"]),
                                attenuation=np.array(li["attenuation"])))
        else:   # directional
            lights.append(Light("directional", col, direction=np.array(li["direction"])))
    r = d["render"]
    return Scene(path, camera, probe, mats, objs, lights, ambient=np.array(d["ambient"]["color"]),
                 diffuse_ibl=r["diffuse"] != "none", background=r["background"], data=d)


def place_camera(camera: Camera, c: dict, given: dict, objs: list, cameras: list, path):
    """The twin of src/scene/framing.rs `place_camera` (docs/scene-format.md, "The camera"):
    camera.gltf takes the named glTF camera; without position the scene's bounding sphere is
    framed from +Z; near and far that the file leaves out are fitted to the objects' bounding
    spheres. `given` is the file's [camera] table."""
    spheres = _bounding_spheres(objs)
    if "gltf" in c:
        found = [g for g in cameras if g["name"] == c["gltf"]]
        if len(found) != 1:
            names = ", ".join(dict.fromkeys(g["name"] for g in cameras)) or "none"
            what = (f"no glTF camera '{c['gltf']}' in the scene's models (their cameras: {names})" if not found
                    else f"'{c['gltf']}' names {len(found)} cameras (models or node instances); it must name one")
            raise ToolError(f"{path}: camera.gltf: {what}")
        g = found[0]
        camera.position, camera.look_at, camera.up = g["position"], g["position"] + g["forward"], g["up"]
        camera.fov_y_deg, camera.ortho_half_height = g["fov_y_deg"], g["ortho_half_height"]
        if "height" not in given and g["aspect"] is not None:
            camera.height = int(min(max(round(camera.width / g["aspect"]), 1), 16384))
        if "near" not in given:
            camera.near = g["znear"]
        far = g["zfar"]
    elif "position" not in c:
        framed = [s for s, o in zip(spheres, _object_entries(objs)) if o.shape != "plane"]
        centre, radius = _enclosing(framed or spheres)
        half_y = math.radians(camera.fov_y_deg) / 2
        half = min(half_y, math.atan(math.tan(half_y) * camera.width / camera.height))
        camera.look_at = centre
        camera.position = centre + np.array([0.0, 0.0, 1.0]) * (radius / math.sin(half))
        far = None
    else:
        return
    spheres = list(spheres)
    f = normalize(camera.look_at - camera.position)
    depth = [float(np.dot(s[0] - camera.position, f)) for s in spheres]
    if "far" not in given:
        camera.far = far if far is not None else max([d + s[1] for d, s in zip(depth, spheres)] + [1e-38]) * 1.01
    if "near" not in given and "gltf" not in c:
        nearest = min([d - s[1] for d, s in zip(depth, spheres)] + [math.inf]) * 0.99
        camera.near = min(max(nearest, camera.far / 1e3), camera.far * 0.5)


def _object_entries(objs):
    """One Obj per [[objects]] entry (a glTF entry gives one per material): the first."""
    seen = {}
    for o in objs:
        seen.setdefault(o.source, o)
    return [seen[k] for k in sorted(seen)]


def _bounding_spheres(objs):
    """Each [[objects]] entry's bounding sphere at rest (src/scene/framing.rs)."""
    out = []
    for k in sorted({o.source for o in objs}):
        parts = [o for o in objs if o.source == k]
        o = parts[0]
        if o.shape == "sphere":
            out.append((np.asarray(o.center, float), float(o.radius)))
        elif o.shape == "plane":
            out.append((np.asarray(o.center, float), float(o.size) / math.sqrt(2)))
        else:
            p = np.concatenate([q.mesh.positions for q in parts])
            centre = (p.min(axis=0) + p.max(axis=0)) / 2
            out.append((centre, float(np.linalg.norm(p - centre, axis=1).max())))
    return out


def _enclosing(spheres):
    if not spheres:
        return np.zeros(3), 1.0
    lo = np.min([c - r for c, r in spheres], axis=0)
    hi = np.max([c + r for c, r in spheres], axis=0)
    centre = (lo + hi) / 2
    return centre, max(max(float(np.linalg.norm(c - centre)) + r for c, r in spheres), 1e-6)


def plane_axes(n):
    """In-plane axes (t1, t2) of a plane with unit normal n, t1 x t2 = n. For axis-aligned
    normals the square is axis-aligned: a = +Z unless n is parallel to Z, then +X; t1 = n x a."""
    n = np.asarray(n, dtype=np.float64)
    a = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.999 else np.array([1.0, 0.0, 0.0])
    t1 = normalize(np.cross(n, a))
    t2 = np.cross(n, t1)
    return t1, t2


# --------------------------------------------------------------------------------------------
# glTF 2.0 binary (.glb) reader: triangles with positions and normals
# --------------------------------------------------------------------------------------------

@dataclass
class Mesh:
    positions: np.ndarray   # (V, 3) world space
    normals: np.ndarray     # (V, 3) world space, unit
    faces: np.ndarray       # (F, 3) int
    face_material: np.ndarray | None = None   # (F,) glTF material index (-1: none)
    materials: list | None = None             # the glTF materials (dicts)
    cameras: list = field(default_factory=list)   # the glTF cameras its nodes place (dicts)
    uv: list = field(default_factory=list)        # TEXCOORD_0, _1: (V, 2) each (0 where absent)
    gltf: dict | None = None   # {"json", "bin", "path"}: the file, for its images (textures)

    def subset(self, sel) -> Mesh:
        f = self.faces[sel]
        used, inv = np.unique(f.reshape(-1), return_inverse=True)
        return Mesh(self.positions[used], self.normals[used], inv.reshape(-1, 3),
                    self.face_material[sel] if self.face_material is not None else None,
                    self.materials, uv=[t[used] for t in self.uv], gltf=self.gltf)


_CT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
       5126: np.float32}
_NC = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _quat_to_mat(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _instanced(js: dict, roots, path) -> tuple[int, int, int]:
    """(node instances, triangles, mesh instances: nodes with a mesh × their
    EXT_mesh_gpu_instancing count) that walking `roots` would produce, memoised per node, so a
    graph whose nodes list one child twice at every level is counted in linear time and refused
    before it is walked (src/scene/gltf_check.rs does the same)."""
    memo: dict = {}
    depth_limit = limit("gltf_node_depth")

    def prim_tris(p):
        acc = p["indices"] if "indices" in p else p["attributes"]["POSITION"]
        return int(js["accessors"][acc]["count"]) // 3

    def count(ni, depth):
        if depth > depth_limit:
            raise ToolError(f"{path}: the node hierarchy is deeper than {depth_limit} levels "
                            "(or has a cycle)")
        if not isinstance(ni, int) or ni < 0:
            raise ToolError(f"{path}: node index {ni!r} is not a node")
        if ni not in memo:
            n = js["nodes"][ni]
            tris = 0
            if "mesh" in n:
                tris = sum(prim_tris(p) for p in js["meshes"][n["mesh"]]["primitives"]
                           if p.get("mode", 4) == 4 and "POSITION" in p["attributes"])
            visits, inst = 1, 1 if "mesh" in n else 0
            for c in n.get("children", []):
                v, t, m = count(c, depth + 1)
                visits, tris, inst = visits + v, tris + t, inst + m
            memo[ni] = (visits, tris, inst)
        return memo[ni]

    totals = [count(r, 0) for r in roots]
    return tuple(sum(t[k] for t in totals) for k in range(3))


def load_glb(path, matrix=None) -> Mesh:
    data = read_input(path, "a .glb file")
    path = Path(path)
    if path.suffix.lower() == ".gltf":
        raise ToolError(f"{path}: only binary glTF (.glb) is supported")
    if len(data) < 20 or data[:4] != b"glTF":
        raise ToolError(f"{path}: not a binary glTF file (bad magic)")
    ver, length = struct.unpack_from("<II", data, 4)
    if ver != 2:
        raise ToolError(f"{path}: unsupported glTF version {ver}")
    pos = 12
    js, binchunk = None, b""
    while pos + 8 <= min(length, len(data)):
        clen, ctype = struct.unpack_from("<II", data, pos)
        chunk = data[pos + 8:pos + 8 + clen]
        if ctype == 0x4E4F534A:
            try:
                js = json.loads(chunk.decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as exc:
                raise ToolError(f"{path}: the glTF JSON chunk is not valid JSON ({exc})") from None
            if not isinstance(js, dict):
                raise ToolError(f"{path}: the glTF JSON chunk is not an object")
        elif ctype == 0x004E4942:
            binchunk = chunk
        pos += 8 + clen + ((4 - clen % 4) % 4 if clen % 4 else 0)
    if js is None:
        raise ToolError(f"{path}: glTF has no JSON chunk")

    def accessor(i, normalized_ok=False):
        a = js["accessors"][i]
        if "sparse" in a:
            raise ToolError(f"{path}: sparse accessors are not supported")
        if "bufferView" not in a:
            raise ToolError(f"{path}: accessor without bufferView")
        bv = js["bufferViews"][a["bufferView"]]
        if bv.get("buffer", 0) != 0 or "uri" in js["buffers"][bv.get("buffer", 0)]:
            raise ToolError(f"{path}: external buffers are not supported")
        dt = np.dtype(_CT[a["componentType"]])
        nc = _NC[a["type"]]
        off = bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        stride = bv.get("byteStride") or dt.itemsize * nc
        cnt = a["count"]
        if not all(isinstance(v, int) and v >= 0 for v in (cnt, off, stride)) or cnt == 0:
            raise ToolError(f"{path}: accessor {i}: count, offset and stride must be "
                            "non-negative integers, the count at least 1")
        if off + stride * (cnt - 1) + dt.itemsize * nc > len(binchunk):
            raise ToolError(f"{path}: accessor {i} lies outside the buffer")
        raw = np.ndarray((cnt, nc), dtype=dt, buffer=binchunk, offset=off,
                         strides=(stride, dt.itemsize))
        with np.errstate(invalid="ignore"):   # a signalling NaN in the file: refused below
            arr = raw.astype(np.float64 if dt == np.float32 else np.int64)
        if dt == np.float32 and not np.isfinite(arr).all():
            raise ToolError(f"{path}: accessor {i} holds a NaN or infinite value")
        if a.get("normalized") and dt != np.float32:
            if not normalized_ok:
                raise ToolError(f"{path}: normalized integer attributes are not supported")
            arr = arr / float(np.iinfo(dt).max)   # KHR_mesh_quantization texture coordinates
        return arr

    P, N, F, FM, UV = [], [], [], [], ([], [])
    nvert = 0

    def node_mat(n):
        if "matrix" in n:
            return np.asarray(n["matrix"], dtype=np.float64).reshape(4, 4).T
        M = np.eye(4)
        S = np.diag(n.get("scale", [1, 1, 1]))
        R = _quat_to_mat(n.get("rotation", [0, 0, 0, 1]))
        M[:3, :3] = R @ S
        M[:3, 3] = n.get("translation", [0, 0, 0])
        return M

    triangles, budget = [0], limit("scene_triangles")
    cams = []

    def visit(ni, parent, depth=0):
        nonlocal nvert
        if depth > limit("gltf_node_depth"):
            raise ToolError(f"{path}: the node hierarchy is deeper than "
                            f"{limit('gltf_node_depth')} levels (or has a cycle)")
        if not isinstance(ni, int) or ni < 0:
            raise ToolError(f"{path}: node index {ni!r} is not a node")
        n = js["nodes"][ni]
        M = parent @ node_mat(n)
        if "mesh" in n:
            for prim in js["meshes"][n["mesh"]]["primitives"]:
                if prim.get("mode", 4) != 4:
                    continue
                attrs = prim["attributes"]
                if "POSITION" not in attrs:
                    continue
                p = accessor(attrs["POSITION"])
                idx = (accessor(prim["indices"]).reshape(-1) if "indices" in prim
                       else np.arange(len(p)))
                if idx.dtype.kind != "i":
                    raise ToolError(f"{path}: a primitive of mesh {n['mesh']} has indices that "
                                    "are not integers")
                if len(idx) % 3 or (len(idx) and (idx.min() < 0 or idx.max() >= len(p))):
                    raise ToolError(f"{path}: a primitive of mesh {n['mesh']} has indices "
                                    f"that are not triangles of its {len(p)} vertices")
                f = idx.reshape(-1, 3)
                triangles[0] += len(f)
                if triangles[0] > budget:
                    raise ToolError(f"{path}: the node graph instances over {budget} triangles "
                                    "(the scene's triangle limit)")
                pw = p @ M[:3, :3].T + M[:3, 3]
                if "NORMAL" in attrs:
                    nm = accessor(attrs["NORMAL"]) @ np.linalg.inv(M[:3, :3])
                else:  # area-weighted vertex normals, as the renderer generates them
                    fn = np.cross(pw[f[:, 1]] - pw[f[:, 0]], pw[f[:, 2]] - pw[f[:, 0]])
                    nm = np.zeros_like(pw)
                    for c in range(3):
                        np.add.at(nm, f[:, c], fn)
                for k in range(2):
                    key = f"TEXCOORD_{k}"
                    t = accessor(attrs[key], True) if key in attrs else np.zeros((len(p), 2))
                    if t.shape != (len(p), 2):
                        raise ToolError(f"{path}: {key} of mesh {n['mesh']} is not one VEC2 "
                                        "per vertex")
                    UV[k].append(t)
                P.append(pw)
                N.append(normalize(nm))
                F.append(f + nvert)
                FM.append(np.full(len(f), int(prim.get("material", -1))))
                nvert += len(pw)
        if "camera" in n:
            cams.append(_camera(js, n["camera"], M, path))
        for c in n.get("children", []):
            visit(c, M, depth + 1)

    try:
        scene = js.get("scene", 0)
        roots = js["scenes"][scene]["nodes"] if "scenes" in js else range(len(js["nodes"]))
        visits, tris, inst = _instanced(js, roots, path)
        if max(visits, tris) > budget:
            raise ToolError(f"{path}: the node graph instances {tris} triangles in {visits} nodes, "
                            f"over the scene's limit of {budget}")
        if inst > limit("gltf_instances"):
            raise ToolError(f"{path}: its node graph makes {inst} mesh instances, over the limit "
                            f"of {limit('gltf_instances')} (docs/reliability.md)")
        top = np.eye(4) if matrix is None else np.asarray(matrix)
        for r in roots:
            visit(r, top)
    except ToolError:
        raise
    except (KeyError, IndexError, ValueError, TypeError, AttributeError, OverflowError) as exc:
        # a hostile document: a missing key, an index past its array, a wrong type
        raise ToolError(f"{path}: malformed glTF ({type(exc).__name__}: {exc})") from None
    if not P:
        raise ToolError(f"{path}: glTF has no triangle meshes")
    return Mesh(np.concatenate(P), np.concatenate(N), np.concatenate(F).astype(np.int64),
                np.concatenate(FM), list(js.get("materials", [])), cams,
                uv=[np.concatenate(t) for t in UV], gltf={"json": js, "bin": binchunk, "path": path})


def _camera(js, i, M, path) -> dict:
    """glTF camera `i` placed by its node's world matrix M (src/scene/gltf_import.rs `camera`)."""
    cam = js["cameras"][i]
    name = cam.get("name") or f"#{i}"
    pos = M[:3, 3].copy()
    fwd, up = normalize(M[:3, :3] @ [0.0, 0.0, -1.0]), normalize(M[:3, :3] @ [0.0, 1.0, 0.0])
    if cam.get("type") == "orthographic":
        o = cam["orthographic"]
        x, y = abs(o["xmag"]), abs(o["ymag"])
        return dict(name=name, position=pos, forward=fwd, up=up, ortho_half_height=y, fov_y_deg=0.0,
                    aspect=x / y, znear=o["znear"], zfar=o["zfar"])
    p = cam["perspective"]
    return dict(name=name, position=pos, forward=fwd, up=up, ortho_half_height=None,
                fov_y_deg=math.degrees(p["yfov"]), aspect=p.get("aspectRatio"), znear=p["znear"],
                zfar=p.get("zfar"))


def write_ply(path, mesh: Mesh, uv=None):
    """Binary little-endian PLY with positions, normals, optionally texture coordinates (u, v
    as glTF has them: v down from the image's top row, as Mitsuba's bitmap reads them) and
    triangles (for Mitsuba)."""
    cols = [mesh.positions, mesh.normals] + ([uv] if uv is not None else [])
    v = np.concatenate(cols, axis=1).astype("<f4")
    f = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"] = 3
    f["i"] = mesh.faces
    hdr = ("ply\nformat binary_little_endian 1.0\n"
           f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
           "property float nx\nproperty float ny\nproperty float nz\n"
           + ("property float u\nproperty float v\n" if uv is not None else "") +
           f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
    with open(path, "wb") as fh:
        fh.write(hdr.encode())
        fh.write(v.tobytes())
        fh.write(f.tobytes())


def probe_view_dir(probe_spec_rotation_deg: float, d):
    """World direction -> probe-image direction (R_y(-angle) d)."""
    return np.asarray(d) @ rot_y(-probe_spec_rotation_deg).T
