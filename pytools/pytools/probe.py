"""A light probe: an image plus its layout; lookup, texel lists and solid-angle-aware resampling."""
from __future__ import annotations

import json
import re
import time
from pathlib import Path

import numpy as np

from . import cli
from . import io as pio
from .io import ToolError
from .layouts import (
    FACE_NAMES,
    Layout,
    canonical_layout,
    guess_layout,
    layout_for_size,
    make_layout,
    normalize,
    rot_y,
    sample_image,
)

# the --layout option of every command that reads a probe
LAYOUT_HELP = ("probe layout (latlong, angular, sphere, cube, exr_cube, vcross, hcross, faces); "
               "guessed from the EXR envmap attribute or the aspect ratio when omitted")


class Probe:
    """image: (H, W, 3) float32 linear radiance; layout: a Layout of the same size.

    `rotation_y_deg` and `intensity` implement the scene's probe transform: the radiance seen in
    world direction d is image_lookup(R_y(-angle) d) * intensity."""

    def __init__(self, image: np.ndarray, layout: str | Layout, path=None,
                 rotation_y_deg: float = 0.0, intensity: float = 1.0):
        image = np.asarray(image, dtype=np.float32)
        if image.ndim != 3 or image.shape[2] < 3:
            raise ToolError(f"{path or 'probe'}: expected an RGB image, got shape {image.shape}")
        self.image = np.ascontiguousarray(image[..., :3])
        h, w = self.image.shape[:2]
        self.layout = layout if isinstance(layout, Layout) else make_layout(layout, w, h)
        if (self.layout.W, self.layout.H) != (w, h):
            raise ToolError(f"{path or 'probe'}: layout size mismatch")
        self.path = path
        self.constant = None          # set for a uniform environment (exact irradiance π L)
        self.rotation_y_deg = float(rotation_y_deg)
        self.intensity = float(intensity)
        self._valid = None

    @property
    def name(self):
        return self.layout.name

    @classmethod
    def constant(cls, color, intensity: float = 1.0):
        img = np.ones((4, 8, 3), np.float32) * np.asarray(color, np.float32)[None, None, :3]
        p = cls(img, "latlong", path="<constant>", intensity=intensity)
        p.constant = np.asarray(color, np.float64)[:3] * intensity
        return p

    @property
    def valid(self):
        if self._valid is None:
            self._valid = self.layout.texel_dirs()[1]
        return self._valid

    def _to_probe_space(self, d):
        d = np.asarray(d, dtype=np.float64)
        if self.rotation_y_deg != 0.0:
            d = d @ rot_y(-self.rotation_y_deg).T
        return d

    def lookup(self, d, filter: str = "bilinear") -> np.ndarray:
        """Radiance in world direction(s) d (..., 3) -> (..., 3) float64."""
        d = self._to_probe_space(d)
        needs_valid = self.layout.name in ("angular", "sphere")
        out = sample_image(self.image, self.layout, d, filter,
                           valid=self.valid if needs_valid else None)
        return out * self.intensity if self.intensity != 1.0 else out

    def texels(self, dtype=np.float64):
        """All texels of the mapped domain: (dirs (M, 3), solid angles (M,), radiance (M, 3)),
        directions in world space (rotation applied), radiance scaled by intensity."""
        d, valid = self.layout.texel_dirs()
        om = self.layout.solid_angles()
        keep = valid & (om > 0)
        dirs = d[keep].astype(dtype)
        if self.rotation_y_deg != 0.0:
            dirs = dirs @ rot_y(self.rotation_y_deg).T.astype(dtype)
        rad = self.image[keep].astype(dtype) * self.intensity
        return dirs, om[keep].astype(dtype), rad


# --------------------------------------------------------------------------------------------
# loading
# --------------------------------------------------------------------------------------------

_FACE_ALT = {"px": ("px", "posx", "+x", "right", "xp", "pos_x"),
             "nx": ("nx", "negx", "-x", "left", "xn", "neg_x"),
             "py": ("py", "posy", "+y", "top", "up", "yp", "pos_y"),
             "ny": ("ny", "negy", "-y", "bottom", "down", "yn", "neg_y"),
             "pz": ("pz", "posz", "+z", "front", "zp", "pos_z"),
             "nz": ("nz", "negz", "-z", "back", "zn", "neg_z")}


def _face_files(path: Path):
    s = str(path)
    if "{face}" in s:
        return [Path(s.replace("{face}", f)) for f in FACE_NAMES]
    if path.is_dir():
        files = [p for p in sorted(path.iterdir()) if p.suffix.lower() in (".hdr", ".exr")]
        out = []
        for f in FACE_NAMES:
            hit = [p for p in files
                   if any(re.search(rf"(^|[_\-.]){re.escape(a)}$", p.stem.lower())
                          for a in _FACE_ALT[f])]
            if len(hit) != 1:
                raise ToolError(f"{path}: need exactly one face file for {f} "
                                f"(names ending in {', '.join(_FACE_ALT[f][:3])}), found {len(hit)}")
            out.append(hit[0])
        return out
    raise ToolError(f"{path}: layout 'faces' needs a folder of six face files or a path with "
                    "'{face}' (px, nx, py, ny, pz, nz)")


def load_probe(path, layout: str | None = None, **kw) -> Probe:
    path = Path(path)
    lay = canonical_layout(layout) if layout else None
    if lay == "faces" or (lay is None and ("{face}" in str(path) or path.is_dir())):
        faces = [pio.read_image(p) for p in _face_files(path)]
        n = faces[0].shape[0]
        for p, f in zip(_face_files(path), faces):
            if f.shape[:2] != (n, n):
                raise ToolError(f"{p}: face must be {n}x{n}, got {f.shape[1]}x{f.shape[0]}")
        return Probe(np.concatenate(faces, axis=0), "faces", path=path, **kw)
    img, header = pio.read_image(path, with_header=True)
    h, w = img.shape[:2]
    if lay is None:
        lay = guess_layout(w, h, header, path)
    try:
        return Probe(img, lay, path=path, **kw)
    except ToolError as exc:
        msg = str(exc)
        raise ToolError(msg if msg.startswith(str(path)) else f"{path}: {msg}") from None


def save_probe_image(path, img: np.ndarray, layout: str):
    """Write an image of a layout; 'faces' writes six files (OUT with {face}, or OUT_px.ext…)."""
    layout = canonical_layout(layout)
    path = Path(path)
    if layout == "faces":
        n = img.shape[1]
        s = str(path)
        for f, name in enumerate(FACE_NAMES):
            p = s.replace("{face}", name) if "{face}" in s else \
                str(path.with_name(f"{path.stem}_{name}{path.suffix}"))
            pio.write_image(p, img[f * n:(f + 1) * n])
        return
    attrs = {"ibl_layout": layout} if path.suffix.lower() == ".exr" else None
    if path.suffix.lower() == ".exr":
        pio.write_exr(path, img, attrs=attrs)
        if layout in ("latlong", "exr_cube"):
            _set_envmap_attr(path, layout)
    else:
        pio.write_image(path, img)


def _set_envmap_attr(path, layout):
    """Tag lat-long / OpenEXR cube strips with the standard `envmap` attribute."""
    try:
        import OpenEXR
        with OpenEXR.File(str(path)) as f:
            f.header()["envmap"] = OpenEXR.ENVMAP_LATLONG if layout == "latlong" \
                else OpenEXR.ENVMAP_CUBE
            f.write(str(path))
    except Exception:  # the attribute is informative only
        pass


# --------------------------------------------------------------------------------------------
# resampling
# --------------------------------------------------------------------------------------------

def _split_texels(probe: Probe, split: int, chunk: int, bright_split: int = 16,
                  bright_share: float = 1e-3):
    """Yield (dirs, solid angles, radiance) of the probe's texels, each split into
    split x split sub-texels (box reconstruction: the radiance is the texel's; the texel's exact
    solid angle is shared by the sub-texels in proportion to the layout's jacobian). Texels that
    hold more than `bright_share` of the probe's energy and are 100x brighter than the median
    (a sun) get bright_split² sub-texels, so that their energy lands in the right output
    texels; the fourth item yielded is the texel fraction of each sub-texel, the fifth whether
    it belongs to such a bright texel."""
    dirs, om, rad = probe.texels()
    lay = probe.layout
    _, valid = lay.texel_dirs()
    omg = lay.solid_angles()
    keep = valid & (omg > 0)
    jj, ii = np.nonzero(keep)
    energy = rad.max(axis=1) * om
    peak = rad.max(axis=1)
    bright = (energy > bright_share * max(energy.sum(), 1e-300)) & (
        peak > 100 * max(float(np.median(peak)), 1e-30))
    rot = rot_y(probe.rotation_y_deg).T if probe.rotation_y_deg != 0 else None
    for sel, k in ((~bright, split), (bright, max(split, bright_split))):
        idx = np.nonzero(sel)[0]
        if len(idx) == 0:
            continue
        if k <= 1:
            for s in range(0, len(idx), chunk):
                ids = idx[s:s + chunk]
                yield dirs[ids], om[ids], rad[ids], np.ones(len(ids)), k != split
            continue
        off = (np.arange(k) + 0.5) / k
        oy, ox = np.meshgrid(off, off, indexing="ij")
        ox, oy = ox.reshape(-1), oy.reshape(-1)
        per = max(1, chunk // (k * k))
        for s in range(0, len(idx), per):
            ids = idx[s:s + per]
            x = ii[ids, None] + ox[None, :]
            y = jj[ids, None] + oy[None, :]
            d, v = lay.pixel_to_dir(x, y)
            jac = np.where(v, lay.jacobian(x, y), 0.0)
            share = jac / np.maximum(jac.sum(axis=1, keepdims=True), 1e-300)
            w = share * om[ids, None]
            if rot is not None:
                d = d @ rot
            r = np.repeat(rad[ids], k * k, axis=0)
            yield d.reshape(-1, 3), w.reshape(-1), r, share.reshape(-1), k != split


def resample(probe: Probe, out_layout: Layout, supersample: int = 4,
             min_scatter: int = 4, split: int = 2,
             chunk: int = 1 << 20) -> np.ndarray:
    """Resample a probe into out_layout with solid-angle-aware filtering.

    Two estimates of each output texel's mean radiance over its footprint:
    - scatter (minification): every source texel, split into split x split sub-texels, is added
      with its exact solid angle into the output texel its centre falls in: an area-weighted
      box filter (no aliasing; the sub-texel split makes the footprint's edges accurate to
      1/split of a source texel);
    - gather (magnification): supersample x supersample points over the output texel, each a
      bilinear lookup in the source, weighted by the output layout's solid-angle jacobian.
    Texels that received at least `min_scatter` source texels use the scatter estimate, the
    others the gather one. A sun (a few texels 100x the median that hold > 0.1 % of the energy
    each) is added as energy / the output texel's exact solid angle, so that its energy is
    kept exactly however the output grid cuts it. Texels outside the output domain (disc layouts, empty cross cells)
    are 0."""
    W, H = out_layout.W, out_layout.H
    acc = np.zeros((H * W, 3))
    wsum = np.zeros(H * W)
    cnt = np.zeros(H * W)
    cells = out_layout.cells
    acc_b = np.zeros((H * W, 3))
    for d, w, r, frac, is_bright in _split_texels(probe, split, chunk):
        x, y, c = out_layout.dir_to_pixel(d)
        cc = cells[c]
        xi = np.clip(np.floor(x).astype(np.int64), cc[:, 0], cc[:, 0] + cc[:, 2] - 1)
        yi = np.clip(np.floor(y).astype(np.int64), cc[:, 1], cc[:, 1] + cc[:, 3] - 1)
        if out_layout.wrap_x:
            xi = np.mod(np.floor(x).astype(np.int64), W)
        idx = yi * W + xi
        if is_bright:
            for k in range(3):
                acc_b[:, k] += np.bincount(idx, weights=w * r[:, k], minlength=H * W)
            continue
        for k in range(3):
            acc[:, k] += np.bincount(idx, weights=w * r[:, k], minlength=H * W)
        wsum += np.bincount(idx, weights=w, minlength=H * W)
        cnt += np.bincount(idx, weights=frac, minlength=H * W)
    out = np.where(wsum[:, None] > 0, acc / np.maximum(wsum, 1e-300)[:, None], 0.0)
    if np.any(acc_b):
        om_out = out_layout.solid_angles().reshape(-1)
        out += acc_b / np.maximum(om_out, 1e-300)[:, None]
    need = cnt < min_scatter
    _, ovalid = out_layout.texel_dirs()
    need &= ovalid.reshape(-1)
    if np.any(need):
        sel = np.nonzero(need)[0]
        off = (np.arange(supersample) + 0.5) / supersample
        ox, oy = np.meshgrid(off, off)
        ox, oy = ox.reshape(-1), oy.reshape(-1)
        per = max(1, chunk // (supersample * supersample))
        for s in range(0, len(sel), per):
            ids = sel[s:s + per]
            px = (ids % W)[:, None] + ox[None, :]
            py = (ids // W)[:, None] + oy[None, :]
            d, v = out_layout.pixel_to_dir(px, py)
            jac = np.where(v, out_layout.jacobian(px, py), 0.0)
            val = probe.lookup(d)
            ws = jac.sum(axis=1)
            out[ids] = (val * jac[..., None]).sum(axis=1) / np.maximum(ws, 1e-300)[:, None]
    out[~ovalid.reshape(-1)] = 0.0
    return out.reshape(H, W, 3).astype(np.float32)


def convert(probe: Probe, to: str, size: int, **kw) -> tuple[np.ndarray, Layout]:
    lay = layout_for_size(to, size)
    return resample(probe, lay, **kw), lay


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_info(a):
    p = load_probe(a.probe, a.layout)
    d, om, rad = p.texels()
    lum = 0.2126 * rad[:, 0] + 0.7152 * rad[:, 1] + 0.0722 * rad[:, 2]
    print(json.dumps({"path": str(a.probe), "layout": p.name, "width": p.layout.W,
                      "height": p.layout.H, "texels": len(om),
                      "solid_angle_sum_over_4pi": float(om.sum() / (4 * 3.141592653589793)),
                      "max_luminance": float(lum.max()),
                      "mean_radiance": [float(x) for x in (rad * om[:, None]).sum(0) / om.sum()]},
                     indent=1))
    return 0


def cmd_convert(a):
    p = load_probe(a.probe, a.layout)
    t = time.perf_counter()
    img, lay = convert(p, a.to, a.size, supersample=a.supersample)
    save_probe_image(a.out, img, lay.name)
    cli.log(f"wrote {a.out}: {p.name} {p.layout.W}x{p.layout.H} -> {lay.name} {lay.W}x{lay.H} "
            f"({time.perf_counter() - t:.2f} s)")
    return 0


def cmd_lookup(a):
    p = load_probe(a.probe, a.layout)
    d = normalize(np.asarray(a.direction, dtype=np.float64))
    print(json.dumps([float(x) for x in p.lookup(d, a.filter)]))
    return 0


def add_arguments(sub):
    """The info, convert and lookup subcommands of `python -m pytools`."""
    s = sub.add_parser("info", help="print a probe's layout, size and statistics")
    s.add_argument("probe")
    s.add_argument("--layout", help=LAYOUT_HELP)
    s.set_defaults(fn=cmd_info)

    s = sub.add_parser("convert", help="resample a probe to another layout/size "
                       "(solid-angle-aware: area-weighted box filter when shrinking, "
                       "supersampled bilinear when enlarging)")
    s.add_argument("probe", help="input probe (.hdr or .exr)")
    s.add_argument("--to", required=True, help="output layout")
    s.add_argument("--size", type=int, required=True,
                   help="face size N (cube layouts, N x N faces), height (latlong, 2N x N) or "
                        "edge (angular/sphere, N x N)")
    s.add_argument("--layout", help=LAYOUT_HELP)
    s.add_argument("--supersample", type=int, default=4,
                   help="k x k samples per output texel when enlarging (default 4)")
    s.add_argument("out", help="output file (.exr or .hdr; 'faces': OUT with {face} or "
                               "OUT_px.ext …)")
    s.set_defaults(fn=cmd_convert)

    s = sub.add_parser("lookup", help="radiance of a probe in one direction (bilinear)")
    s.add_argument("probe")
    s.add_argument("direction", type=float, nargs=3, metavar="XYZ",
                   help="direction x y z (normalised here)")
    s.add_argument("--layout", help=LAYOUT_HELP)
    s.add_argument("--filter", choices=("bilinear", "nearest"), default="bilinear")
    s.set_defaults(fn=cmd_lookup)
