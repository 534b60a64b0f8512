"""Direction <-> texel conventions (docs/conventions.md is the one source of truth).

Directions are unit vectors (..., 3) in world space: right-handed, +Y up.
Pixel coordinates are continuous: pixel (i, j) (column i, row j, row 0 on top) covers
[i, i+1] x [j, j+1], its centre is (i + 0.5, j + 0.5).

Layouts (name: image size for face size / height N):
  latlong   2N x N    equirectangular, centre column faces +Z, top row +Y
  angular   N x N     Debevec light probe, centre -Z
  sphere    N x N     mirror-ball sphere map, centre -Z
  cube      N x 6N    GPU cube convention, faces +X,-X,+Y,-Y,+Z,-Z top to bottom, face uv v-down
  exr_cube  N x 6N    OpenEXR envmap=cube strip (ImfEnvmap.cpp; pixel centres scaled by N-1)
  vcross    3N x 4N   vertical cross (HDRShop)
  hcross    4N x 3N   horizontal cross
  faces     six files in the GPU cube convention (held in memory as a `cube` strip)
"""
from __future__ import annotations

import math

import numpy as np

from .io import ToolError

PI = math.pi
FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")
LAYOUT_NAMES = ("latlong", "angular", "sphere", "cube", "exr_cube", "vcross", "hcross", "faces")
ALIASES = {
    "equirect": "latlong", "equirectangular": "latlong", "lat-long": "latlong",
    "latlon": "latlong",
    "probe": "angular", "lightprobe": "angular", "angular_map": "angular",
    "mirrorball": "sphere", "mirror_ball": "sphere", "spheremap": "sphere", "sphere_map": "sphere",
    "cube_gpu": "cube", "gpu_cube": "cube", "cubemap": "cube", "cube_strip": "cube",
    "openexr_cube": "exr_cube", "exrcube": "exr_cube", "envmap_cube": "exr_cube",
    "strip": "exr_cube",   # the renderer's name for it (probe.layout = "strip")
    "cross": "vcross", "vertical_cross": "vcross", "vertical-cross": "vcross",
    "horizontal_cross": "hcross", "horizontal-cross": "hcross",
    "six_faces": "faces",
}


def canonical_layout(name: str) -> str:
    n = name.strip().lower()
    n = ALIASES.get(n, n)
    if n not in LAYOUT_NAMES:
        raise ToolError(f"unknown layout {name!r} (known: {', '.join(LAYOUT_NAMES)})")
    return n


# --------------------------------------------------------------------------------------------
# small vector helpers
# --------------------------------------------------------------------------------------------

def normalize(d):
    d = np.asarray(d, dtype=np.float64)
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    return d / np.where(n > 0, n, 1.0)


def rot_y(angle_deg: float) -> np.ndarray:
    """R_y(angle): right-handed rotation about +Y (counter-clockwise seen from above)."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _stack(x, y, z):
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


# --------------------------------------------------------------------------------------------
# lat-long
# --------------------------------------------------------------------------------------------

def latlong_dir_to_uv(d):
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    u = np.arctan2(x, -z) / (2 * PI)
    u = u - np.floor(u)
    u = np.where(u >= 1.0, 0.0, u)
    v = np.arccos(np.clip(y, -1.0, 1.0)) / PI
    return u, v


def latlong_uv_to_dir(u, v):
    phi = 2 * PI * np.asarray(u, dtype=np.float64)
    theta = PI * np.asarray(v, dtype=np.float64)
    st = np.sin(theta)
    return _stack(st * np.sin(phi), np.cos(theta), -st * np.cos(phi))


# --------------------------------------------------------------------------------------------
# angular map (Debevec)
# --------------------------------------------------------------------------------------------

def angular_dir_to_uv(d):
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    rxy = np.sqrt(x * x + y * y)
    small = rxy < 1e-12
    r = np.arccos(np.clip(-z, -1.0, 1.0)) / (PI * np.where(small, 1.0, rxy))
    a = np.where(small, 0.0, x * r)
    b = np.where(small, np.where(z > 0, -1.0, 0.0), y * r)
    return (a + 1) / 2, (1 - b) / 2


def angular_uv_to_dir(u, v):
    """-> (d, valid); valid is False outside the unit disc."""
    a = 2 * np.asarray(u, dtype=np.float64) - 1
    b = 1 - 2 * np.asarray(v, dtype=np.float64)
    rho = np.sqrt(a * a + b * b)
    th = PI * np.minimum(rho, 1.0)
    safe = np.where(rho > 0, rho, 1.0)
    st = np.sin(th)
    d = _stack(np.where(rho > 0, a / safe * st, 0.0), np.where(rho > 0, b / safe * st, 0.0),
               -np.cos(th))
    return d, rho <= 1.0


# --------------------------------------------------------------------------------------------
# mirror-ball sphere map
# --------------------------------------------------------------------------------------------

def sphere_dir_to_uv(d):
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    one_mz = 1.0 - z
    rim = one_mz < 1e-6
    r = 1.0 / (2.0 * np.sqrt(2.0 * np.where(rim, 1.0, one_mz)))
    u = np.where(rim, 0.5, 0.5 + r * x)
    v = np.where(rim, 1.0, 0.5 - r * y)
    return u, v


def sphere_uv_to_dir(u, v):
    a = 2 * np.asarray(u, dtype=np.float64) - 1
    b = 1 - 2 * np.asarray(v, dtype=np.float64)
    rho = np.sqrt(a * a + b * b)
    th = 2 * np.arcsin(np.minimum(rho, 1.0))
    safe = np.where(rho > 0, rho, 1.0)
    st = np.sin(th)
    d = _stack(np.where(rho > 0, a / safe * st, 0.0), np.where(rho > 0, b / safe * st, 0.0),
               -np.cos(th))
    return d, rho <= 1.0


# --------------------------------------------------------------------------------------------
# cube maps
# --------------------------------------------------------------------------------------------

def major_axis_face(d):
    """Face index 0..5 (+X,-X,+Y,-Y,+Z,-Z) of the largest |component|; ties x, then y, then z."""
    d = np.asarray(d, dtype=np.float64)
    ax, ay, az = np.abs(d[..., 0]), np.abs(d[..., 1]), np.abs(d[..., 2])
    isx = (ax >= ay) & (ax >= az)
    isy = ~isx & (ay >= az)
    axis = np.where(isx, 0, np.where(isy, 1, 2))
    comp = np.take_along_axis(d, axis[..., None], axis=-1)[..., 0]
    return axis * 2 + (comp < 0), np.maximum(np.where(isx, ax, np.where(isy, ay, az)), 1e-300)


def cube_dir_to_face_uv(d):
    """GPU convention -> (face, u, v), u right, v down, in [0, 1]."""
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    face, m = major_axis_face(d)
    sc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                   [-z / m, z / m, x / m, x / m, x / m, -x / m])
    tc = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                   [-y / m, -y / m, z / m, -z / m, -y / m, -y / m])
    return face, (sc + 1) / 2, (tc + 1) / 2


def cube_face_uv_to_dir(face, u, v):
    """GPU convention (table in conventions.md); returns unnormalised-then-normalised d."""
    face = np.asarray(face)
    sc = 2 * np.asarray(u, dtype=np.float64) - 1
    tc = 2 * np.asarray(v, dtype=np.float64) - 1
    one = np.ones_like(sc)
    x = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [one, -one, sc, sc, sc, -sc])
    y = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [-tc, -tc, one, -one, -tc, -tc])
    z = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [-sc, sc, tc, -tc, one, -one])
    return normalize(_stack(x, y, z))


# crosses: (row, col) of each face, and s,t <-> direction
VCROSS_CELLS = {2: (0, 1), 1: (1, 0), 5: (1, 1), 0: (1, 2), 3: (2, 1), 4: (3, 1)}
HCROSS_CELLS = {2: (0, 1), 1: (1, 0), 5: (1, 1), 0: (1, 2), 4: (1, 3), 3: (2, 1)}


def cross_dir_to_face_st(d, horizontal=False):
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    face, m = major_axis_face(d)
    zs = -x / m if horizontal else x / m
    zt = y / m if horizontal else -y / m
    s = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [z / m, -z / m, x / m, x / m, zs, x / m])
    t = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [y / m, y / m, z / m, -z / m, zt, y / m])
    return face, s, t


def cross_face_st_to_dir(face, s, t, horizontal=False):
    face = np.asarray(face)
    s = np.asarray(s, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    one = np.ones_like(s)
    zx = -s if horizontal else s
    zy = t if horizontal else -t
    x = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [one, -one, s, s, zx, s])
    y = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [t, t, one, -one, zy, t])
    z = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [s, -s, t, -t, one, -one])
    return normalize(_stack(x, y, z))


def exrcube_dir_to_face_pxpy(d, n: int):
    """OpenEXR envmap=cube: -> (face, px, py), pixel-centre coordinates inside the face
    (centre of pixel k is at k; 0 … N-1)."""
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    face, m = major_axis_face(d)
    mm = float(n - 1)
    isx, isy = face < 2, (face >= 2) & (face < 4)
    a = np.where(isx, (y / m + 1) / 2, (x / m + 1) / 2)
    b = np.where(isx | isy, (z / m + 1) / 2, (y / m + 1) / 2)
    A, B = a * mm, b * mm
    px = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                   [B, mm - B, A, A, mm - A, A])
    py = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                   [mm - A, mm - A, mm - B, B, mm - B, mm - B])
    return face, px, py


def exrcube_face_pxpy_to_dir(face, px, py, n: int):
    face = np.asarray(face)
    mm = float(max(n - 1, 1))
    px = np.asarray(px, dtype=np.float64) / mm
    py = np.asarray(py, dtype=np.float64) / mm
    a = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [1 - py, 1 - py, px, px, 1 - px, px])
    b = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [px, 1 - px, 1 - py, py, 1 - py, 1 - py])
    p, q = 2 * a - 1, 2 * b - 1
    one = np.ones_like(p)
    x = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [one, -one, p, p, p, p])
    y = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [p, p, one, -one, q, q])
    z = np.select([face == 0, face == 1, face == 2, face == 3, face == 4, face == 5],
                  [q, q, q, q, one, -one])
    return normalize(_stack(x, y, z))


def _area_el(x, y):
    return np.arctan2(x * y, np.sqrt(x * x + y * y + 1.0))


def cube_texel_solid_angle(x0, y0, x1, y1):
    """Exact solid angle of the face-plane rectangle [x0,x1]x[y0,y1] (plane at distance 1)."""
    return _area_el(x0, y0) - _area_el(x0, y1) - _area_el(x1, y0) + _area_el(x1, y1)


def cube_face_solid_angles(n: int) -> np.ndarray:
    """(n, n) exact texel solid angles of a face with texels of width 2/n (GPU, crosses)."""
    e = np.linspace(-1.0, 1.0, n + 1)
    om = cube_texel_solid_angle(e[None, :-1], e[:-1, None], e[None, 1:], e[1:, None])
    return np.abs(om)


def exrcube_face_solid_angles(n: int) -> np.ndarray:
    """OpenEXR strip: texel k has its centre at 2k/(n-1) - 1 and spans ±1/(n-1), clamped."""
    m = n - 1
    c = 2.0 * np.arange(n) / m - 1.0
    lo = np.clip(c - 1.0 / m, -1, 1)
    hi = np.clip(c + 1.0 / m, -1, 1)
    om = cube_texel_solid_angle(lo[None, :], lo[:, None], hi[None, :], hi[:, None])
    return np.abs(om)


# --------------------------------------------------------------------------------------------
# Layout objects: an image of W x H texels with a direction mapping
# --------------------------------------------------------------------------------------------

class Layout:
    """Base class. Subclasses implement dir_to_pixel, pixel_to_dir, jacobian and cells."""
    name = "?"
    wrap_x = False

    def __init__(self, width: int, height: int):
        self.W, self.H = int(width), int(height)
        self._dirs = None
        self._omega = None
        self._valid = None

    # --- to implement ---
    def dir_to_pixel(self, d):
        """-> (x, y, cell) continuous pixel coords (centre of (i,j) at i+.5, j+.5) and the
        index of the cell (face) used for clamping; see `cells`."""
        raise NotImplementedError

    def pixel_to_dir(self, x, y):
        """continuous pixel coords -> (d, valid)."""
        raise NotImplementedError

    def jacobian(self, x, y):
        """solid angle per unit pixel area at continuous pixel position (x, y)."""
        raise NotImplementedError

    @property
    def cells(self) -> np.ndarray:
        """(n_cells, 4) int array of (x0, y0, w, h) rectangles in which bilinear filtering is
        clamped."""
        return np.array([[0, 0, self.W, self.H]])

    # --- generic ---
    def _texel_grid(self):
        j, i = np.meshgrid(np.arange(self.H) + 0.5, np.arange(self.W) + 0.5, indexing="ij")
        return i, j

    def texel_dirs(self):
        """(H, W, 3) texel-centre directions and (H, W) valid mask."""
        if self._dirs is None:
            i, j = self._texel_grid()
            d, valid = self.pixel_to_dir(i, j)
            self._dirs, self._valid = d, valid
        return self._dirs, self._valid

    def solid_angles(self):
        """(H, W) solid angle of every texel (0 outside the mapped domain)."""
        if self._omega is None:
            self._omega = self._solid_angles()
        return self._omega

    def _solid_angles(self, ss: int | None = None, ss_edge: int = 32):
        """Generic: integrate the (smooth) jacobian over each texel with ss x ss midpoint
        samples (3 for large images, up to 16 for small ones); texels cut by the domain's
        boundary (a disc's rim) get ss_edge x ss_edge."""
        if ss is None:
            ss = int(np.clip(math.ceil(320 / max(self.W, self.H)), 3, 16))
        out = np.zeros((self.H, self.W))
        off = (np.arange(ss) + 0.5) / ss
        rows = max(1, (1 << 21) // max(1, self.W * ss * ss))
        for j0 in range(0, self.H, rows):
            j1 = min(self.H, j0 + rows)
            y = (np.arange(j0, j1)[:, None, None, None] + off[None, None, :, None])
            x = (np.arange(self.W)[None, :, None, None] + off[None, None, None, :])
            x, y = np.broadcast_arrays(x, y)
            _, valid = self.pixel_to_dir(x, y)
            jac = np.where(valid, self.jacobian(x, y), 0.0)
            out[j0:j1] = jac.mean(axis=(2, 3))
        jj, ii = np.nonzero(self._boundary_texels())
        if len(jj):
            off = (np.arange(ss_edge) + 0.5) / ss_edge
            oy, ox = np.meshgrid(off, off, indexing="ij")
            for k in range(0, len(jj), 4096):
                x = ii[k:k + 4096, None] + ox.reshape(1, -1)
                y = jj[k:k + 4096, None] + oy.reshape(1, -1)
                _, valid = self.pixel_to_dir(x, y)
                jac = np.where(valid, self.jacobian(x, y), 0.0)
                out[jj[k:k + 4096], ii[k:k + 4096]] = jac.mean(axis=1)
        return out


    def _boundary_texels(self):
        """Texels whose corners are not all inside (or all outside) the domain."""
        cj, ci = np.meshgrid(np.arange(self.H + 1), np.arange(self.W + 1), indexing="ij")
        _, cv = self.pixel_to_dir(ci.astype(float), cj.astype(float))
        cv = cv.astype(np.int8)
        s = cv[:-1, :-1] + cv[1:, :-1] + cv[:-1, 1:] + cv[1:, 1:]
        return (s > 0) & (s < 4)


class LatLong(Layout):
    name = "latlong"
    wrap_x = True

    def dir_to_pixel(self, d):
        u, v = latlong_dir_to_uv(d)
        return u * self.W, v * self.H, np.zeros(np.shape(u), np.int64)

    def pixel_to_dir(self, x, y):
        d = latlong_uv_to_dir(np.asarray(x) / self.W, np.asarray(y) / self.H)
        return d, np.ones(d.shape[:-1], bool)

    def jacobian(self, x, y):
        th = PI * np.asarray(y, dtype=np.float64) / self.H
        return (2 * PI / self.W) * (PI / self.H) * np.sin(th) + 0.0 * np.asarray(x)

    def _solid_angles(self):
        th = PI * np.arange(self.H + 1) / self.H
        row = (2 * PI / self.W) * (np.cos(th[:-1]) - np.cos(th[1:]))
        return np.repeat(row[:, None], self.W, axis=1)


class _Disc(Layout):
    def dir_to_pixel(self, d):
        u, v = self._fwd(d)
        return u * self.W, v * self.H, np.zeros(np.shape(u), np.int64)

    def pixel_to_dir(self, x, y):
        return self._inv(np.asarray(x) / self.W, np.asarray(y) / self.H)


    def _boundary_texels(self):
        """Texels within a half diagonal of the unit circle (the rim of the disc)."""
        j, i = np.meshgrid(np.arange(self.H) + 0.5, np.arange(self.W) + 0.5, indexing="ij")
        a = 2 * i / self.W - 1
        b = 1 - 2 * j / self.H
        rho = np.sqrt(a * a + b * b)
        return np.abs(rho - 1) <= math.hypot(1.0 / self.W, 1.0 / self.H) * 1.01


class Angular(_Disc):
    name = "angular"
    _fwd = staticmethod(angular_dir_to_uv)
    _inv = staticmethod(angular_uv_to_dir)

    def jacobian(self, x, y):
        a = 2 * np.asarray(x, dtype=np.float64) / self.W - 1
        b = 1 - 2 * np.asarray(y, dtype=np.float64) / self.H
        rho = np.sqrt(a * a + b * b)
        f = np.where(rho > 1e-9, PI * np.sin(PI * np.minimum(rho, 1)) / np.maximum(rho, 1e-9),
                     PI * PI)
        return f * (2.0 / self.W) * (2.0 / self.H)


class Sphere(_Disc):
    name = "sphere"
    _fwd = staticmethod(sphere_dir_to_uv)
    _inv = staticmethod(sphere_uv_to_dir)

    def jacobian(self, x, y):
        return np.full(np.broadcast(np.asarray(x), np.asarray(y)).shape,
                       4.0 * (2.0 / self.W) * (2.0 / self.H))


class _CubeLike(Layout):
    """Six N x N cells. Subclasses give the cell origins and the face-local mapping."""

    def __init__(self, n: int, width: int, height: int):
        super().__init__(width, height)
        self.N = int(n)
        org = np.zeros((6, 2), np.int64)
        for f in range(6):
            org[f] = self._cell_origin(f)
        self._org = org
        # lookup of face by cell (for pixel_to_dir): grid of cells -> face or -1
        self._cellgrid = -np.ones((self.H // self.N, self.W // self.N), np.int64)
        for f in range(6):
            self._cellgrid[org[f, 1] // self.N, org[f, 0] // self.N] = f

    @property
    def cells(self):
        c = np.zeros((6, 4), np.int64)
        c[:, 0:2] = self._org
        c[:, 2:4] = self.N
        return c

    def dir_to_pixel(self, d):
        face, fx, fy = self._fwd_local(d)
        return self._org[face, 0] + fx, self._org[face, 1] + fy, face

    def _face_at(self, x, y):
        cx = np.clip(np.floor(np.asarray(x) / self.N).astype(np.int64), 0,
                     self._cellgrid.shape[1] - 1)
        cy = np.clip(np.floor(np.asarray(y) / self.N).astype(np.int64), 0,
                     self._cellgrid.shape[0] - 1)
        return self._cellgrid[cy, cx]

    def pixel_to_dir(self, x, y):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        face = self._face_at(x, y)
        valid = (face >= 0) & (x >= 0) & (x <= self.W) & (y >= 0) & (y <= self.H)
        f = np.maximum(face, 0)
        fx = x - self._org[f, 0]
        fy = y - self._org[f, 1]
        return self._inv_local(f, fx, fy), valid

    def _solid_angles(self):
        out = np.zeros((self.H, self.W))
        om = self._face_omega()
        for f in range(6):
            x0, y0 = self._org[f]
            out[y0:y0 + self.N, x0:x0 + self.N] = om
        return out

    def _face_omega(self):
        return cube_face_solid_angles(self.N)

    def jacobian(self, x, y):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        f = np.maximum(self._face_at(x, y), 0)
        p = 2 * (x - self._org[f, 0]) / self.N - 1
        q = 2 * (y - self._org[f, 1]) / self.N - 1
        return (2.0 / self.N) ** 2 / (1 + p * p + q * q) ** 1.5


class GpuCube(_CubeLike):
    """N x 6N strip, faces top to bottom, GPU face convention."""
    name = "cube"

    def __init__(self, n):
        super().__init__(n, n, 6 * n)

    def _cell_origin(self, f):
        return (0, f * self.N)

    def _fwd_local(self, d):
        face, u, v = cube_dir_to_face_uv(d)
        return face, u * self.N, v * self.N

    def _inv_local(self, f, fx, fy):
        return cube_face_uv_to_dir(f, fx / self.N, fy / self.N)


class Faces(GpuCube):
    name = "faces"


class ExrCube(_CubeLike):
    name = "exr_cube"

    def __init__(self, n):
        super().__init__(n, n, 6 * n)

    def _cell_origin(self, f):
        return (0, f * self.N)

    def _fwd_local(self, d):
        face, px, py = exrcube_dir_to_face_pxpy(d, self.N)
        return face, px + 0.5, py + 0.5

    def _inv_local(self, f, fx, fy):
        return exrcube_face_pxpy_to_dir(f, fx - 0.5, fy - 0.5, self.N)

    def _face_omega(self):
        return exrcube_face_solid_angles(self.N)

    def jacobian(self, x, y):
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        f = np.maximum(self._face_at(x, y), 0)
        m = self.N - 1
        p = 2 * (x - self._org[f, 0] - 0.5) / m - 1
        q = 2 * (y - self._org[f, 1] - 0.5) / m - 1
        inside = (np.abs(p) <= 1) & (np.abs(q) <= 1)
        return np.where(inside, (2.0 / m) ** 2 / (1 + p * p + q * q) ** 1.5, 0.0)


class Cross(_CubeLike):
    def __init__(self, n, horizontal: bool):
        self.horizontal = horizontal
        self.name = "hcross" if horizontal else "vcross"
        cells = HCROSS_CELLS if horizontal else VCROSS_CELLS
        self._rc = cells
        super().__init__(n, (4 if horizontal else 3) * n, (3 if horizontal else 4) * n)

    def _cell_origin(self, f):
        r, c = self._rc[f]
        return (c * self.N, r * self.N)

    def _fwd_local(self, d):
        face, s, t = cross_dir_to_face_st(d, self.horizontal)
        return face, (s + 1) / 2 * self.N, (1 - t) / 2 * self.N

    def _inv_local(self, f, fx, fy):
        s = 2 * fx / self.N - 1
        t = 1 - 2 * fy / self.N
        return cross_face_st_to_dir(f, s, t, self.horizontal)


def make_layout(name: str, width: int, height: int) -> Layout:
    """Layout object for an existing image of width x height."""
    name = canonical_layout(name)
    if name == "latlong":
        return LatLong(width, height)
    if name in ("angular", "sphere"):
        return (Angular if name == "angular" else Sphere)(width, height)
    if name in ("cube", "faces", "exr_cube"):
        if height != 6 * width:
            raise ToolError(f"a {name} strip must be N wide and 6N high, got {width}x{height}")
        return {"cube": GpuCube, "faces": Faces, "exr_cube": ExrCube}[name](width)
    if name == "vcross":
        if width * 4 != height * 3 or width % 3:
            raise ToolError(f"a vertical cross must be 3N x 4N, got {width}x{height}")
        return Cross(width // 3, False)
    if name == "hcross":
        if width * 3 != height * 4 or width % 4:
            raise ToolError(f"a horizontal cross must be 4N x 3N, got {width}x{height}")
        return Cross(width // 4, True)
    raise ToolError(f"unknown layout {name!r}")  # pragma: no cover


def layout_for_size(name: str, n: int) -> Layout:
    """Layout object of an output image for `--size N` (face size, or height for latlong)."""
    name = canonical_layout(name)
    n = int(n)
    if n < 2:
        raise ToolError(f"size must be at least 2, got {n}")
    w, h = {
        "latlong": (2 * n, n), "angular": (n, n), "sphere": (n, n), "cube": (n, 6 * n),
        "faces": (n, 6 * n), "exr_cube": (n, 6 * n), "vcross": (3 * n, 4 * n),
        "hcross": (4 * n, 3 * n)}[name]
    return make_layout(name, w, h)


def guess_layout(width: int, height: int, header: dict | None = None, path=None) -> str:
    header = header or {}
    env = str(header.get("envmap", "")).lower()
    if "latlong" in env:
        return "latlong"
    if "cube" in env:
        return "exr_cube"
    lay = header.get("ibl_layout")
    if lay:
        return canonical_layout(str(lay))
    if width == 2 * height:
        return "latlong"
    if width == height:
        return "angular"
    if width * 4 == height * 3:
        return "vcross"
    if width * 3 == height * 4:
        return "hcross"
    if height == 6 * width:
        return "cube"
    raise ToolError(f"{path or 'image'}: cannot guess the probe layout of a {width}x{height} "
                    "image; give it explicitly (--layout)")


# --------------------------------------------------------------------------------------------
# sampling
# --------------------------------------------------------------------------------------------

def _cube_tap(layout, face, tx, ty, W):
    """Flat image index of face-local texel (tx, ty) of `face`, taken from the neighbouring
    face when it lies outside."""
    n = layout.N
    out = (tx < 0) | (tx >= n) | (ty < 0) | (ty >= n)
    tf, tx, ty = face.copy(), tx.copy(), ty.copy()
    if np.any(out):
        o = np.nonzero(out)[0]
        d = layout._inv_local(face[o], tx[o] + 0.5, ty[o] + 0.5)
        f2, fx, fy = layout._fwd_local(d)
        tf[o] = f2
        tx[o] = np.clip(np.floor(fx).astype(np.int64), 0, n - 1)
        ty[o] = np.clip(np.floor(fy).astype(np.int64), 0, n - 1)
    org = layout._org[tf]
    return (org[:, 1] + ty) * W + org[:, 0] + tx


def sample_image(img: np.ndarray, layout: Layout, d, filter: str = "bilinear",
                 valid: np.ndarray | None = None):
    """Look up img (H, W, C) in direction(s) d (..., 3) -> (..., C) float64."""
    d = np.asarray(d, dtype=np.float64)
    shp = d.shape[:-1]
    dd = d.reshape(-1, 3)
    x, y, cell = layout.dir_to_pixel(dd)
    cells = layout.cells[cell]
    cx0, cy0, cw, ch = cells[:, 0], cells[:, 1], cells[:, 2], cells[:, 3]
    flat = img.reshape(-1, img.shape[-1])
    W = img.shape[1]
    if filter == "nearest":
        xi = np.floor(x).astype(np.int64) - cx0
        yi = np.floor(y).astype(np.int64) - cy0
        xi = np.mod(xi, cw) if layout.wrap_x else np.clip(xi, 0, cw - 1)
        yi = np.clip(yi, 0, ch - 1)
        out = flat[(yi + cy0) * W + xi + cx0].astype(np.float64)
        return out.reshape(shp + (img.shape[-1],))
    xf = x - 0.5 - cx0
    yf = y - 0.5 - cy0
    x0 = np.floor(xf)
    y0 = np.floor(yf)
    fx = xf - x0
    fy = yf - y0
    x0 = x0.astype(np.int64)
    y0 = y0.astype(np.int64)
    x1 = x0 + 1
    y1 = y0 + 1
    if isinstance(layout, _CubeLike):
        # seamless: a tap outside its face is taken from the neighbouring face (its texel
        # centre extended on the face plane, turned into a direction and mapped back)
        idx = [_cube_tap(layout, cell, x0 + a, y0 + b, W) for a, b in ((0, 0), (1, 0), (0, 1),
                                                                       (1, 1))]
    else:
        if layout.wrap_x:
            x0, x1 = np.mod(x0, cw), np.mod(x1, cw)
        else:
            x0, x1 = np.clip(x0, 0, cw - 1), np.clip(x1, 0, cw - 1)
        y0, y1 = np.clip(y0, 0, ch - 1), np.clip(y1, 0, ch - 1)
        idx = [(y0 + cy0) * W + x0 + cx0, (y0 + cy0) * W + x1 + cx0,
               (y1 + cy0) * W + x0 + cx0, (y1 + cy0) * W + x1 + cx0]
    wts = [(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy]
    if valid is not None:
        vf = valid.reshape(-1)
        wts = [w * vf[i] for w, i in zip(wts, idx)]
        tot = wts[0] + wts[1] + wts[2] + wts[3]
        bad = tot <= 0
        if np.any(bad):  # no valid neighbour: fall back to the nearest texel
            wts[0] = np.where(bad, 1.0, wts[0])
            tot = np.where(bad, 1.0, tot)
        wts = [w / tot for w in wts]
    out = sum(flat[i].astype(np.float64) * w[:, None] for i, w in zip(idx, wts))
    return out.reshape(shp + (img.shape[-1],))
