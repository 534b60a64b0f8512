"""Mirror-ball photographs -> lat-long light probes (docs/dissertation.md, §5.2.1.1 and §5.3.1;
docs/acquisition.md, "Unwrapping a mirror ball").

Geometry. Seen from far away (orthographically), the point of a unit mirror ball at image
position (a, b) ∈ unit disc (a right, b up) has the normal n = (−a, b, −√(1 − a² − b²)) when the
camera looks along +Z from the −Z side, and reflects the view ray v = +Z into
    r = v − 2 (v·n) n,   the angle θ between r and the camera direction −Z being 2 asin ρ,
ρ = √(a² + b²). That is the sphere map of docs/conventions.md (`layouts.sphere_uv_to_dir`:
centre −Z, θ = 2 asin ρ) with one difference: a photograph shows the reflection mirrored, so
the photo's right (a > 0) sees −X where the sphere map puts +X. Reading a photo therefore
flips it left-right before the sphere-map formula (`photo=True`; `photo=False` reads an image
already in the sphere-map convention, e.g. from `pytools convert --to sphere`).

Sampling. The map is equal-area (4 units of solid angle per unit of (a, b) area) but not
conformal: along a radius dθ/dρ = 2/√(1 − ρ²), so a pixel covers a radial strip ∝ 1/cos(θ/2)
of the sphere. At the centre (θ = 0: the camera and the photographer, at −Z) the ball samples
best; at the rim (θ → π: the singular direction +Z, straight behind the ball) a pixel spreads
over a whole ring and ball-edge errors blow up. `view_weight` is that radial density
cos(θ/2), raised to the 4th power for the merge, with the camera's own cone (θ < blob) cut
out.

Two views. A second photo taken after walking A degrees around the ball (counter-clockwise
seen from above, right-handed about +Y) sees world direction d at its local direction
R_y(−A) d, as a probe with rotation_y_deg = A. The merge is Σ_k w_k L_k / Σ_k w_k with w_k =
`view_weight` of each view's local direction: with A = 90° each view's camera and singular
direction fall where the other view samples well (θ = 90°), so both disappear.
"""
from __future__ import annotations

import math
import time

import numpy as np

from . import cli
from .io import ToolError, check_hdr_out, read_image
from .layouts import LatLong, latlong_uv_to_dir, rot_y, sphere_dir_to_uv, sphere_uv_to_dir


def _noop(*a):
    pass


# --------------------------------------------------------------------------------------------
# sampling a ball photo
# --------------------------------------------------------------------------------------------

def _bilinear(img, x, y):
    """img (H, W, C) at continuous pixel coords (centre of (i, j) at i + .5, j + .5), clamped."""
    H, W = img.shape[:2]
    xf = np.clip(x - 0.5, 0, W - 1)
    yf = np.clip(y - 0.5, 0, H - 1)
    x0 = np.minimum(np.floor(xf).astype(np.int64), W - 2 if W > 1 else 0)
    y0 = np.minimum(np.floor(yf).astype(np.int64), H - 2 if H > 1 else 0)
    fx = (xf - x0)[..., None]
    fy = (yf - y0)[..., None]
    x1 = np.minimum(x0 + 1, W - 1)
    y1 = np.minimum(y0 + 1, H - 1)
    return ((img[y0, x0] * (1 - fx) + img[y0, x1] * fx) * (1 - fy)
            + (img[y1, x0] * (1 - fx) + img[y1, x1] * fx) * fy)


def perspective_theta(distance, n=4097):
    """(ρ, θ) tables for a pinhole camera `distance` ball radii from the centre: the image
    radius ρ (1 at the silhouette) of the ball point that reflects the direction at angle θ
    from the camera. Orthographic (distance → ∞): θ = 2 asin ρ, the sphere map."""
    D = float(distance)
    if D <= 1.0:
        raise ToolError(f"--distance must be > 1 ball radius, got {D:g}")
    rho = np.linspace(0.0, 1.0, n)
    alpha = np.arctan(rho * math.tan(math.asin(1.0 / D)))
    ca, sa = np.cos(alpha), np.sin(alpha)
    s = D * ca - np.sqrt(np.maximum(D * D * ca * ca - D * D + 1.0, 0.0))
    px, pz = s * sa, -D + s * ca                       # hit point (normal), y = 0
    dot = sa * px + ca * pz
    rz = ca - 2 * dot * pz
    return rho, np.arccos(np.clip(-rz, -1.0, 1.0))


def local_to_ball_pixel(d_local, cx, cy, r, photo=True, distance=None):
    """Local directions (…, 3) -> continuous pixel coords in the photo of a ball of centre
    (cx, cy) and radius r pixels, and ρ (the normalised radius). distance=None: the sphere-map
    formula (orthographic); else the tabulated pinhole mapping of `perspective_theta`."""
    if distance is None:
        u, v = sphere_dir_to_uv(d_local)
        a, b = 2 * u - 1, 1 - 2 * v
    else:
        d = np.asarray(d_local, np.float64)
        rho_t, th_t = perspective_theta(distance)
        theta = np.arccos(np.clip(-d[..., 2], -1.0, 1.0))
        rho = np.interp(theta, th_t, rho_t)
        rxy = np.hypot(d[..., 0], d[..., 1])
        safe = np.where(rxy > 1e-12, rxy, 1.0)
        a = np.where(rxy > 1e-12, rho * d[..., 0] / safe, 0.0)
        b = np.where(rxy > 1e-12, rho * d[..., 1] / safe, np.where(d[..., 2] > 0, -1.0, 0.0))
    if photo:
        a = -a
    rho = np.hypot(a, b)
    # keep the lookup inside the last whole pixel ring: beyond it the bilinear taps would mix
    # in whatever surrounds the ball (the few degrees around the singular direction smear)
    lim = max(0.0, 1.0 - 1.0 / max(r, 1.0))
    k = np.where(rho > lim, lim / np.maximum(rho, 1e-12), 1.0)
    return cx + a * k * r, cy - b * k * r, rho


def ball_pixel_dirs(n, photo=True):
    """(n, n, 3) local directions of the pixel centres of an n×n ball crop (orthographic) and
    the inside mask."""
    c = (np.arange(n) + 0.5) / n
    v, u = np.meshgrid(c, c, indexing="ij")
    if photo:
        u = 1.0 - u
    return sphere_uv_to_dir(u, v)


def view_weight(d_local, blob_deg=30.0):
    """How well a ball photo samples local direction d: cos⁴(θ/2) = (1 − ρ²)² (θ from the
    camera direction −Z; 0 at the singular direction +Z), times a smooth cut of the camera's
    cone: 0 for θ < blob, 1 beyond 1.5·blob.

    cos²(θ/2) ∝ (dρ/dθ)² is the inverse variance of a direction error caused by a fixed error
    in the image (a misplaced rim, a blurred pixel); squaring it again lets the better view
    take over quickly where both see a direction (the two-view test leaves 0.15 % error near
    each singular direction with cos², 0.015 % with cos⁴)."""
    d = np.asarray(d_local, np.float64)
    theta = np.arccos(np.clip(-d[..., 2], -1.0, 1.0))
    w = np.cos(theta / 2) ** 4
    if blob_deg > 0:
        b = math.radians(blob_deg)
        s = np.clip((theta - b) / (0.5 * b), 0.0, 1.0)
        w = w * s * s * (3 - 2 * s)
    return w


# --------------------------------------------------------------------------------------------
# finding the ball in a photo
# --------------------------------------------------------------------------------------------

def _blur3(a):
    p = np.pad(a, 1, mode="edge")
    a = (p[:-2] + 2 * p[1:-1] + p[2:]) / 4
    return (a[:, :-2] + 2 * a[:, 1:-1] + a[:, 2:]) / 4


def find_ball(img, r_min=None, r_max=None, log=_noop):
    """-> (cx, cy, r) of the most circular strong edge in an image, in pixels.

    1. edges: Sobel gradient of the log luminance (so a dim ball in a bright room counts as
       much as a bright one), keeping the strongest 5 % of pixels;
    2. Hough voting along each edge pixel's gradient: every radius in [r_min, r_max] votes
       for a centre on both sides (the ball may be darker or brighter than its surround); the
       blurred vote map's peak is the centre;
    3. the radius is the peak of the histogram of edge distances from that centre, counting
       only edges whose gradient points radially;
    4. a least-squares circle fit (Kåsa) to the edge pixels within 3 px of that circle
       refines centre and radius to sub-pixel."""
    img = np.asarray(img, np.float64)
    H, W = img.shape[:2]
    r_min = r_min or 0.1 * min(H, W)
    r_max = r_max or 0.5 * min(H, W)
    lum = img[..., :3] @ np.array([0.2126, 0.7152, 0.0722]) if img.ndim == 3 else img
    g = np.log(np.maximum(lum, 0) + 1e-4 * max(float(np.median(lum)), 1e-6))
    g = _blur3(g)
    p = np.pad(g, 1, mode="edge")
    gx = (p[:-2, 2:] + 2 * p[1:-1, 2:] + p[2:, 2:] - p[:-2, :-2] - 2 * p[1:-1, :-2]
          - p[2:, :-2]) / 8
    gy = (p[2:, :-2] + 2 * p[2:, 1:-1] + p[2:, 2:] - p[:-2, :-2] - 2 * p[:-2, 1:-1]
          - p[:-2, 2:]) / 8
    mag = np.hypot(gx, gy)
    thr = np.percentile(mag, 95)
    ys, xs = np.nonzero(mag > max(thr, 1e-12))
    if len(xs) < 16:
        raise ToolError("--find-ball: no edges in the image")
    if len(xs) > 60000:   # enough votes; keep the strongest
        keep = np.argsort(mag[ys, xs])[-60000:]
        ys, xs = ys[keep], xs[keep]
    nx = gx[ys, xs] / mag[ys, xs]
    ny = gy[ys, xs] / mag[ys, xs]
    wt = np.sqrt(mag[ys, xs])
    acc = np.zeros((H, W))
    radii = np.arange(math.floor(r_min), math.ceil(r_max) + 1, 1.0)
    for rr in radii:
        for sgn in (1.0, -1.0):
            cx = np.round(xs + 0.5 + sgn * rr * nx - 0.5).astype(np.int64)
            cy = np.round(ys + 0.5 + sgn * rr * ny - 0.5).astype(np.int64)
            ok = (cx >= 0) & (cx < W) & (cy >= 0) & (cy < H)
            np.add.at(acc, (cy[ok], cx[ok]), wt[ok])
    acc = _blur3(_blur3(acc))
    jy, jx = np.unravel_index(np.argmax(acc), acc.shape)
    cx, cy = jx + 0.5, jy + 0.5
    ex, ey = xs + 0.5 - cx, ys + 0.5 - cy
    dist = np.hypot(ex, ey)
    radial = np.abs(ex * nx + ey * ny) / np.maximum(dist, 1e-9)
    sel = (radial > 0.9) & (dist >= r_min) & (dist <= r_max)
    if sel.sum() < 8:
        raise ToolError("--find-ball: no circular edge found")
    hist = np.bincount(np.round(dist[sel]).astype(np.int64), weights=wt[sel])
    hist = np.convolve(hist, [1, 2, 1], mode="same")
    r = float(np.argmax(hist))
    for _ in range(3):  # Kåsa fit: x² + y² + D x + E y + F = 0, on edges near the circle
        near = sel & (np.abs(np.hypot(xs + 0.5 - cx, ys + 0.5 - cy) - r) < 3.0)
        if near.sum() < 8:
            break
        X, Y = xs[near] + 0.5, ys[near] + 0.5
        M = np.stack([X, Y, np.ones_like(X)], axis=1)
        sol = np.linalg.lstsq(M, -(X * X + Y * Y), rcond=None)[0]
        cx, cy = -sol[0] / 2, -sol[1] / 2
        r = float(math.sqrt(max(cx * cx + cy * cy - sol[2], 1e-9)))
    log(f"found ball: centre ({cx:.2f}, {cy:.2f}) px, radius {r:.2f} px")
    return float(cx), float(cy), float(r)


# --------------------------------------------------------------------------------------------
# unwrapping and merging
# --------------------------------------------------------------------------------------------

class BallView:
    """One photographed ball: image (H, W, 3), circle (cx, cy, r) in pixels, yaw in degrees
    (where the camera stood, as a probe's rotation_y_deg)."""

    def __init__(self, image, cx=None, cy=None, r=None, yaw_deg=0.0, photo=True, distance=None):
        self.image = np.asarray(image, np.float32)
        H, W = self.image.shape[:2]
        self.cx = W / 2 if cx is None else float(cx)
        self.cy = H / 2 if cy is None else float(cy)
        self.r = min(W, H) / 2 if r is None else float(r)
        self.yaw = float(yaw_deg)
        self.photo = photo
        self.distance = distance

    def local(self, d_world):
        return np.asarray(d_world) @ rot_y(self.yaw)   # = R_y(−yaw) d for row vectors

    def sample(self, d_world):
        """Radiance (…, 3) this view records for world directions d (…, 3)."""
        dl = self.local(d_world)
        x, y, _ = local_to_ball_pixel(dl, self.cx, self.cy, self.r, self.photo, self.distance)
        return _bilinear(self.image, x, y)


def unwrap(views, size=256, supersample=2, blob_deg=30.0, log=_noop):
    """Lat-long (size × 2·size, float32) from one or more BallViews.

    One view: every direction from that ball (the photographer stays at −Z, the singular
    direction +Z is smeared). Several: the weighted merge of the module docstring; where no
    view has weight (all inside camera cones), the radial density alone decides."""
    if size < 2:
        raise ToolError(f"--size must be at least 2, got {size}")
    lay = LatLong(2 * size, size)
    H, W = lay.H, lay.W
    out = np.zeros((H, W, 3))
    ss = max(1, int(supersample))
    off = (np.arange(ss) + 0.5) / ss
    rows = max(1, 1 << 16 // (W * ss * ss))
    for y0 in range(0, H, rows):
        y1 = min(H, y0 + rows)
        acc = np.zeros((y1 - y0, W, 3))
        for oy in off:
            for ox in off:
                j, i = np.meshgrid(np.arange(y0, y1) + oy, np.arange(W) + ox, indexing="ij")
                d = latlong_uv_to_dir(i / W, j / H)
                if len(views) == 1:
                    acc += views[0].sample(d)
                    continue
                ws = np.stack([view_weight(v.local(d), blob_deg) for v in views])
                none = ws.sum(axis=0) <= 1e-9
                if none.any():
                    ws[:, none] = np.stack([view_weight(v.local(d), 0.0) for v in views])[:, none]
                num = sum(w[..., None] * v.sample(d) for w, v in zip(ws, views))
                acc += num / ws.sum(axis=0)[..., None]
        out[y0:y1] = acc / (ss * ss)
    return out.astype(np.float32)


# --------------------------------------------------------------------------------------------
# a rendered mirror ball (ground truth for the tests and docs/acquisition.md)
# --------------------------------------------------------------------------------------------

def render_mirror_ball(probe, n=256, yaw_deg=0.0, distance=1e4, margin=0.0, background=0.0,
                       supersample=2):
    """Photograph a unit mirror ball under `probe` (a pytools Probe, world directions) with a
    pinhole camera at `distance` ball radii, standing at R_y(yaw)·(0, 0, −distance), looking
    at the ball's centre, up +Y. The n×n image frames the silhouette exactly (plus `margin`,
    a fraction of the radius on each side). Ray traced: the perspective camera and the
    mirror's reflection law, not the sphere-map formula. -> (n, n, 3) float32."""
    R = rot_y(yaw_deg)
    D = float(distance)
    fwd = R @ np.array([0.0, 0.0, 1.0])
    up = np.array([0.0, 1.0, 0.0])
    right = np.cross(fwd, up)                      # −X for the first view
    eye = -D * fwd
    half = math.tan(math.asin(1.0 / D)) * (1.0 + margin)   # half-width of the image plane at 1
    img = np.zeros((n, n, 3))
    ss = max(1, int(supersample))
    off = (np.arange(ss) + 0.5) / ss
    for oy in off:
        for ox in off:
            j, i = np.meshgrid(np.arange(n) + oy, np.arange(n) + ox, indexing="ij")
            sx = (2 * i / n - 1) * half
            sy = (1 - 2 * j / n) * half
            dirs = fwd + sx[..., None] * right + sy[..., None] * up
            dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
            # |eye + s·dir|² = 1
            b = dirs @ eye
            c = eye @ eye - 1.0
            disc = b * b - c
            hit = disc > 0
            s = -b - np.sqrt(np.maximum(disc, 0))
            p = eye + s[..., None] * dirs
            refl = dirs - 2 * np.sum(dirs * p, axis=-1, keepdims=True) * p
            col = probe.lookup(refl.reshape(-1, 3)).reshape(n, n, 3)
            img += np.where(hit[..., None], col, background)
    return (img / (ss * ss)).astype(np.float32)


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

# Bounds of one unwrap (docs/reliability.md, "pytools"): the lat-long is 2H x H texels, each
# from supersample² lookups in every view; all of them together at most MAX_UNWRAP_LOOKUPS
# (2^26: about 20 s on two cores; the default 256 with 2 x 2 and two views is 2^20).
MAX_UNWRAP_SIZE = 4096
MAX_SUPERSAMPLE = 8
MAX_UNWRAP_LOOKUPS = 1 << 26


def check_unwrap_args(a) -> None:
    """Every number the command takes is finite and in its range, before any work."""
    if not 8 <= a.size <= MAX_UNWRAP_SIZE:
        raise ToolError(f"--size {a.size}: expected 8 to {MAX_UNWRAP_SIZE} (the lat-long's height)")
    if not 1 <= a.supersample <= MAX_SUPERSAMPLE:
        raise ToolError(f"--supersample {a.supersample}: expected 1 to {MAX_SUPERSAMPLE}")
    if a.distance is not None and not (math.isfinite(a.distance) and a.distance > 1.0):
        raise ToolError(f"--distance {a.distance}: expected a finite number of ball radii > 1")
    if not math.isfinite(a.second_yaw_deg):
        raise ToolError(f"--second-yaw-deg {a.second_yaw_deg}: expected a finite angle")
    if not (math.isfinite(a.blob_deg) and 0 < a.blob_deg <= 90):
        raise ToolError(f"--blob-deg {a.blob_deg}: expected an angle in (0, 90]")
    views = 2 if a.second else 1
    lookups = 2 * a.size * a.size * a.supersample ** 2 * views
    if lookups > MAX_UNWRAP_LOOKUPS:
        raise ToolError(f"--size {a.size} --supersample {a.supersample} with {views} view(s): "
                        f"{lookups} lookups, over the budget of {MAX_UNWRAP_LOOKUPS} (lower one)")


def cmd_unwrap(a):
    from .probe import save_probe_image
    check_hdr_out(a.out)
    check_unwrap_args(a)

    def view(path, yaw):
        img = read_image(path)
        cx = cy = r = None
        if a.find_ball:
            cx, cy, r = find_ball(img, log=cli.log_err)
        elif img.shape[0] != img.shape[1]:
            raise ToolError(f"{path}: {img.shape[1]}x{img.shape[0]} is not a square crop of the "
                            "ball (crop it, or pass --find-ball)")
        return BallView(img, cx, cy, r, yaw_deg=yaw, photo=not a.sphere_map,
                        distance=a.distance)
    views = [view(a.ball, 0.0)]
    if a.second:
        views.append(view(a.second, a.second_yaw_deg))
    elif a.second_yaw_deg:
        raise ToolError("--second-yaw-deg without --second")
    t0 = time.perf_counter()
    out = unwrap(views, size=a.size, supersample=a.supersample, blob_deg=a.blob_deg)
    save_probe_image(a.out, out, "latlong")      # EXR: envmap = latlong, ibl_layout
    cli.log_err(f"wrote {a.out}: lat-long {out.shape[1]}x{out.shape[0]} from {len(views)} "
                f"view{'s' if len(views) > 1 else ''} ({time.perf_counter() - t0:.1f} s)")
    return 0


def add_arguments(sub):
    """The unwrap subcommand of `python -m pytools`."""
    s = sub.add_parser("unwrap", help="mirror-ball photo(s) -> lat-long probe; a second view "
                       "removes the camera and the singular direction (docs/acquisition.md)")
    s.add_argument("ball", help="HDR photo of the ball (.hdr/.exr): a square crop with the ball "
                                "touching the edges, or any photo with --find-ball")
    s.add_argument("--out", required=True, help="output lat-long (.exr or .hdr)")
    s.add_argument("--size", type=int, default=256, help="lat-long height H (2H x H; "
                   "default 256)")
    s.add_argument("--find-ball", action="store_true",
                   help="locate the ball's circle in the photo (Hough vote on edges)")
    s.add_argument("--second", metavar="BALL2", help="a second photo of the ball")
    s.add_argument("--second-yaw-deg", type=float, default=0.0,
                   help="how far the camera walked around the ball for --second, degrees "
                        "counter-clockwise seen from above (90 is ideal)")
    s.add_argument("--blob-deg", type=float, default=30.0,
                   help="half-angle of the camera/photographer cone at each ball's centre "
                        "that the merge leaves to the other view (default 30)")
    s.add_argument("--distance", type=float, default=None,
                   help="camera distance in ball radii: corrects the perspective (default: "
                        "orthographic, the sphere-map formula)")
    s.add_argument("--sphere-map", action="store_true",
                   help="the input is already a sphere map in the conventions.md orientation "
                        "(not a photo, which is mirrored)")
    s.add_argument("--supersample", type=int, default=2,
                   help="k x k samples per output texel (default 2)")
    s.set_defaults(fn=cmd_unwrap)
