"""The renderer's TOML scene format (read with tomllib), the camera and glTF (.glb) meshes."""
from __future__ import annotations

import json
import math
import struct
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .io import ToolError
from .layouts import normalize, rot_y
from .probe import Probe, load_probe


@dataclass
class Camera:
    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    fov_y_deg: float
    width: int
    height: int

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
        pixel centre). Pixel (i, j), row 0 on top."""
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
    diffuse_ibl: bool = True        # [render] diffuse = "sh" (True) | "none"
    background: bool = True         # [render] background

    def ambient_color(self):
        return self.ambient


def _vec(v, n, what, path, default=None):
    if v is None:
        if default is None:
            raise ToolError(f"{path}: missing {what}")
        v = default
    try:
        a = np.asarray(v, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise ToolError(f"{path}: {what} must be a list of {n} numbers, got {v!r}") from None
    if a.size == 1 and n > 1:
        a = np.repeat(a, n)
    if a.size != n:
        raise ToolError(f"{path}: {what} must have {n} numbers, got {v!r}")
    return a


def _lighting(v, path):
    v = str(v).lower()
    v = {"blinn": "blinn-phong", "blinn_phong": "blinn-phong"}.get(v, v)
    if v not in ("lambert", "phong", "blinn-phong"):
        raise ToolError(f"{path}: lighting must be lambert, phong or blinn-phong, got {v!r}")
    return v


def gltf_material(g: dict, name: str) -> Material:
    """docs/scene-format.md: a glTF metallic-roughness material in our terms."""
    pbr = g.get("pbrMetallicRoughness", {}) if g else {}
    b = np.asarray(pbr.get("baseColorFactor", [1, 1, 1, 1]), float)[:3]
    m = float(pbr.get("metallicFactor", 1.0))
    r = float(pbr.get("roughnessFactor", 1.0))
    a = max(r * r, 1e-6)
    return Material(name=name, ambient=np.zeros(3), diffuse=b * (1 - m),
                    specular=0.04 * (1 - m) + b * m,
                    shininess=float(np.clip(2 / (a * a) - 2, 1, 10000)),
                    reflectivity=m * (1 - r), lighting="blinn-phong", shading="phong")


def euler_xyz_deg(r) -> np.ndarray:
    """rotation_deg = [rx, ry, rz] in degrees, applied about X, then Y, then Z (R = Rz Ry Rx)."""
    rx, ry, rz = (math.radians(a) for a in r)
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), \
        math.cos(rz), math.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def load_scene(path) -> Scene:
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ToolError(f"{path}: not valid TOML: {exc}") from None
    base = path.parent
    cam = data.get("camera")
    if not isinstance(cam, dict):
        raise ToolError(f"{path}: missing [camera] table")
    camera = Camera(position=_vec(cam.get("position"), 3, "camera.position", path),
                    look_at=_vec(cam.get("look_at"), 3, "camera.look_at", path, [0, 0, 0]),
                    up=_vec(cam.get("up"), 3, "camera.up", path, [0, 1, 0]),
                    fov_y_deg=float(cam.get("fov_y_deg", 45.0)),
                    width=int(cam.get("width", 256)), height=int(cam.get("height", 256)))
    if camera.width < 1 or camera.height < 1:
        raise ToolError(f"{path}: camera width/height must be positive")
    pr = data.get("probe")
    if pr is None:   # no probe: a black environment
        probe = ProbeSpec(None, None, 1.0, 0.0, np.zeros(3))
    else:
        if not isinstance(pr, dict):
            raise ToolError(f"{path}: [probe] must be a table")
        color = pr.get("color")
        ppath = pr.get("path")
        faces = pr.get("faces")
        if sum(x is not None for x in (color, ppath, faces)) != 1:
            raise ToolError(f"{path}: [probe] needs exactly one of path, faces or color")
        if faces is not None and (not isinstance(faces, list) or len(faces) != 6):
            raise ToolError(f"{path}: probe.faces must list 6 files (+X, -X, +Y, -Y, +Z, -Z)")
        probe = ProbeSpec(path=(base / ppath) if ppath is not None else None,
                          layout=pr.get("layout"), intensity=float(pr.get("intensity", 1.0)),
                          rotation_y_deg=float(pr.get("rotation_y_deg", 0.0)),
                          color=_vec(color, 3, "probe.color", path) if color is not None
                          else None,
                          faces=[base / f for f in faces] if faces is not None else None)
    amb = data.get("ambient", {})
    ambient = _vec(amb.get("color") if isinstance(amb, dict) else None, 3, "ambient.color",
                   path, [1, 1, 1])
    rnd = data.get("render", {}) if isinstance(data.get("render", {}), dict) else {}
    diffuse_mode = str(rnd.get("diffuse", "sh")).lower()
    # every image-based diffuse method approximates the same exact irradiance E(n)
    if diffuse_mode not in ("sh", "irradiance-map", "none"):
        raise ToolError(f"{path}: render.diffuse must be 'sh', 'irradiance-map' or 'none', got {diffuse_mode!r}")
    mats = {}
    for m in data.get("materials", []):
        name = m.get("name")
        if not name:
            raise ToolError(f"{path}: a [[materials]] entry has no name")
        mats[name] = Material(
            name=name, ambient=_vec(m.get("ambient"), 3, f"{name}.ambient", path, [0, 0, 0]),
            diffuse=_vec(m.get("diffuse"), 3, f"{name}.diffuse", path, [0.8, 0.8, 0.8]),
            specular=_vec(m.get("specular"), 3, f"{name}.specular", path, [0, 0, 0]),
            shininess=float(m.get("shininess", 32.0)),
            reflectivity=float(m.get("reflectivity", 0.0)),
            lighting=_lighting(m.get("lighting", "phong"), path),
            shading=str(m.get("shading", "phong")).lower())
    default = Material("default", np.zeros(3), np.full(3, 0.8), np.zeros(3), 32.0, 0.0,
                       "phong", "phong")
    objs = []
    for k, o in enumerate(data.get("objects", [])):
        shape = str(o.get("shape", "")).lower()
        mname = o.get("material")
        if mname is not None and mname not in mats:
            raise ToolError(f"{path}: object {k} uses unknown material {mname!r}")
        mat = mats.get(mname, default)
        if shape == "sphere":
            objs.append(Obj("sphere", mat, center=_vec(o.get("center"), 3, "sphere.center", path,
                                                        [0, 0, 0]),
                            radius=float(o.get("radius", 1.0))))
        elif shape == "plane":
            objs.append(Obj("plane", mat,
                            center=_vec(o.get("center"), 3, "plane.center", path, [0, 0, 0]),
                            normal=normalize(_vec(o.get("normal"), 3, "plane.normal", path,
                                                  [0, 1, 0])),
                            size=float(o.get("size", 10.0))))
        elif shape in ("gltf", "glb", "mesh"):
            if "path" not in o:
                raise ToolError(f"{path}: gltf object {k} has no path")
            t = _vec(o.get("translation"), 3, "translation", path, [0, 0, 0])
            r = _vec(o.get("rotation_deg"), 3, "rotation_deg", path, [0, 0, 0])
            s_ = _vec(o.get("scale"), 3, "scale", path, [1, 1, 1])
            M = np.eye(4)
            M[:3, :3] = euler_xyz_deg(r) @ np.diag(s_)
            M[:3, 3] = t
            gpath = base / o["path"]
            mesh = load_glb(gpath, M)
            overrides = o.get("material_overrides", {}) or {}
            label = o.get("name") or gpath.stem
            for gi in np.unique(mesh.face_material):
                sub = mesh.subset(mesh.face_material == gi)
                if mname is not None:
                    m_ = mat
                else:
                    g = mesh.materials[gi] if gi >= 0 else {}
                    gname = (g or {}).get("name")
                    if gname in overrides:
                        if overrides[gname] not in mats:
                            raise ToolError(f"{path}: object {k}: material_overrides names "
                                            f"unknown material {overrides[gname]!r}")
                        m_ = mats[overrides[gname]]
                    else:
                        m_ = gltf_material(g, f"{label}/{gname or ('default' if gi < 0 else gi)}")
                objs.append(Obj("gltf", m_, path=gpath, matrix=M, mesh=sub))
        else:
            raise ToolError(f"{path}: object {k} has unsupported shape {shape!r} "
                            "(sphere, plane, gltf)")
        for ob in objs:
            if ob.source < 0:
                ob.source = k
    lights = []
    for k, l in enumerate(data.get("lights", [])):
        kind = str(l.get("kind", "point")).lower()
        col = _vec(l.get("color"), 3, "light.color", path, [1, 1, 1]) * float(
            l.get("intensity", 1.0))
        if kind == "point":
            lights.append(Light("point", col, position=_vec(l.get("position"), 3,
                                                            "light.position", path),
                                attenuation=_vec(l.get("attenuation"), 3, "light.attenuation",
                                                 path, [1, 0, 0])))
        elif kind == "directional":
            lights.append(Light("directional", col,
                                direction=normalize(_vec(l.get("direction"), 3,
                                                         "light.direction", path))))
        elif kind == "ambient":
            lights.append(Light("ambient", col))
        else:
            raise ToolError(f"{path}: light {k} has unsupported kind {kind!r}")
    return Scene(path, camera, probe, mats, objs, lights, ambient=ambient,
                 diffuse_ibl=diffuse_mode != "none", background=bool(rnd.get("background", True)))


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

    def subset(self, sel) -> Mesh:
        f = self.faces[sel]
        used, inv = np.unique(f.reshape(-1), return_inverse=True)
        return Mesh(self.positions[used], self.normals[used], inv.reshape(-1, 3),
                    self.face_material[sel] if self.face_material is not None else None,
                    self.materials)


_CT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
       5126: np.float32}
_NC = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def _quat_to_mat(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def load_glb(path, matrix=None) -> Mesh:
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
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
            js = json.loads(chunk.decode("utf-8"))
        elif ctype == 0x004E4942:
            binchunk = chunk
        pos += 8 + clen + ((4 - clen % 4) % 4 if clen % 4 else 0)
    if js is None:
        raise ToolError(f"{path}: glTF has no JSON chunk")

    def accessor(i):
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
        if off + stride * (cnt - 1) + dt.itemsize * nc > len(binchunk):
            raise ToolError(f"{path}: accessor {i} lies outside the buffer")
        raw = np.ndarray((cnt, nc), dtype=dt, buffer=binchunk, offset=off,
                         strides=(stride, dt.itemsize))
        arr = raw.astype(np.float64 if dt == np.float32 else np.int64)
        if a.get("normalized") and dt != np.float32:
            raise ToolError(f"{path}: normalized integer attributes are not supported")
        return arr

    P, N, F, FM = [], [], [], []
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

    def visit(ni, parent):
        nonlocal nvert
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
                f = idx.reshape(-1, 3)
                pw = p @ M[:3, :3].T + M[:3, 3]
                if "NORMAL" in attrs:
                    nm = accessor(attrs["NORMAL"]) @ np.linalg.inv(M[:3, :3])
                else:  # area-weighted vertex normals, as the renderer generates them
                    fn = np.cross(pw[f[:, 1]] - pw[f[:, 0]], pw[f[:, 2]] - pw[f[:, 0]])
                    nm = np.zeros_like(pw)
                    for c in range(3):
                        np.add.at(nm, f[:, c], fn)
                P.append(pw)
                N.append(normalize(nm))
                F.append(f + nvert)
                FM.append(np.full(len(f), int(prim.get("material", -1))))
                nvert += len(pw)
        for c in n.get("children", []):
            visit(c, M)

    try:
        scene = js.get("scene", 0)
        roots = js["scenes"][scene]["nodes"] if "scenes" in js else range(len(js["nodes"]))
        top = np.eye(4) if matrix is None else np.asarray(matrix)
        for r in roots:
            visit(r, top)
    except ToolError:
        raise
    except (KeyError, IndexError, ValueError, TypeError) as exc:
        raise ToolError(f"{path}: malformed glTF ({type(exc).__name__}: {exc})") from None
    if not P:
        raise ToolError(f"{path}: glTF has no triangle meshes")
    return Mesh(np.concatenate(P), np.concatenate(N), np.concatenate(F).astype(np.int64),
                np.concatenate(FM), list(js.get("materials", [])))


def write_ply(path, mesh: Mesh):
    """Binary little-endian PLY with positions, normals and triangles (for Mitsuba)."""
    v = np.concatenate([mesh.positions, mesh.normals], axis=1).astype("<f4")
    f = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"] = 3
    f["i"] = mesh.faces
    hdr = ("ply\nformat binary_little_endian 1.0\n"
           f"element vertex {len(v)}\nproperty float x\nproperty float y\nproperty float z\n"
           "property float nx\nproperty float ny\nproperty float nz\n"
           f"element face {len(f)}\nproperty list uchar int vertex_indices\nend_header\n")
    with open(path, "wb") as fh:
        fh.write(hdr.encode())
        fh.write(v.tobytes())
        fh.write(f.tobytes())


def probe_view_dir(probe_spec_rotation_deg: float, d):
    """World direction -> probe-image direction (R_y(-angle) d)."""
    return np.asarray(d) @ rot_y(-probe_spec_rotation_deg).T
