"""Mitsuba 3's `envmap` against the renderer's background (docs/pytools.md, "The probe on
Mitsuba's lat-long grid").

Mitsuba puts lat-long row j at v = j/(H − 1) (rows on the poles), the renderer at
v = (j + ½)/H, so reference.mitsuba_envmap_image hands Mitsuba our bilinear lookup sampled on
Mitsuba's grid, 8x finer than the probe and aligned with its texel centres (exact:
test_envmap_grid.py). Here the bare probe (pisa, 256×128) seen through a 90°
camera is rendered by Mitsuba (box pixel filter, 256 spp: noise-free enough, the envmap is
the only thing seen) and by `ibl render` with `cube_size = 512` (so the renderer's cube is not
the limit) and compared by the median relative luminance error |L − L_ref| / max(L_ref, 1e-3).

The image is 256×256: a pixel spans 0.35°, a quarter of a pisa texel. At 64² (1.4° pixels)
the renderer's own trilinear mip filtering of the background differs from a box average over
the pixel by 0.4-0.8 % median in busy views — more than anything the hand-off does — and
there the blur of the old 2x grid happens to be closer to the renderer's (docs/pytools.md has
the table). Both cameras put pixel (i, j)'s centre at ((i + ½)/W, (j + ½)/H) of the image
plane (docs/conventions.md; Mitsuba: `perspective`, fov_axis "y", box filter = uniform over the
pixel), which test_mitsuba_camera_agrees_with_the_pixel_centres checks.

Skipped when mitsuba is not importable or the renderer binary is missing (CI: fails)."""
import numpy as np
import pytest
from conftest import asset, lum, write_scene
from pytools.scene import load_scene

mi = pytest.importorskip("mitsuba", reason="mitsuba is not installed (pip install mitsuba)")

from pytools import reference as ref  # noqa: E402
from test_renderer import ibl_bin, render  # noqa: E402

SIZE = 256
SPP = 256
# +X and slightly up: the arcade, windows and bright sky of pisa (the busiest view measured)
VIEW = ([1.0, 0.2, 0.0], [0.0, 1.0, 0.0])


def _rel(a, b):
    return np.abs(lum(a) - lum(b)) / np.maximum(lum(b), 1e-3)


@pytest.fixture(scope="module")
def views(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("mitsuba_envmap")
    ibl = ibl_bin()
    fwd, up = VIEW
    s = write_scene(tmp / "bg.toml", probe=str(asset("pisa.hdr")), camera={
        "position": [0.0, 0.0, 0.0], "look_at": fwd, "up": up, "fov_y_deg": 90.0,
        "width": SIZE, "height": SIZE})
    s.write_text(s.read_text().replace("[probe]\n", "[probe]\ncube_size = 512\n"))
    assert ibl.is_file()
    frame = render(s, tmp / "out")
    sc = load_scene(s)
    # 8: the aligned 8x grid (default); -2: the old unaligned 2x grid (docs/pytools.md);
    # 0: the probe's own pixels
    mits = {up_: ref.render_mitsuba(sc, spp=SPP, progress=False, envmap_upsample=up_)[0]
            for up_ in (8, -2, 0)}
    return sc, frame, mits


def test_mitsuba_background_matches_the_renderers_with_the_8x_grid(views):
    """8x grid: median relative luminance error < 0.3 % (measured 0.059 %), mean < 0.6 %
    (0.41 %)."""
    _, frame, mits = views
    rel = _rel(frame, mits[8])
    print(f"8x: median {np.median(rel):.5f} mean {rel.mean():.5f}")
    assert np.median(rel) < 0.003
    assert rel.mean() < 0.006


def test_old_hand_offs_are_measurably_worse(views):
    """The probe's own pixels handed over unchanged (rows half a texel off) fail the 0.3 %
    bound (measured median 0.81 %, mean 1.86 %); the old unaligned 2x grid passes it but is
    measurably worse than the aligned 8x (median 0.090 % vs 0.059 %, mean 0.61 % vs 0.41 %):
    between its grid lines Mitsuba's second bilinear interpolation cuts the corners of ours."""
    _, frame, mits = views
    med = {k: float(np.median(_rel(frame, v))) for k, v in mits.items()}
    mean = {k: float(_rel(frame, v).mean()) for k, v in mits.items()}
    print("median", med, "mean", mean)
    assert med[0] > 0.003 and med[0] > 5 * med[8], med
    assert med[-2] > 1.25 * med[8], med
    assert mean[-2] > 1.25 * mean[8], mean


def test_mitsuba_camera_agrees_with_the_pixel_centres(views):
    """Mitsuba (8x grid) against our own lookup averaged over each pixel (8x8 sub-pixel rays
    of Camera.rays, the renderer's pixel-centre convention): median < 0.05 % (measured 0.03 %),
    while the same lookup shifted by half a pixel in x or y is > 3x further off, so the two
    cameras agree to well under half a pixel."""
    sc, _, mits = views
    probe = sc.probe.load()
    cam = sc.camera
    d = cam.rays(8)
    e = float(np.median(_rel(probe.lookup(d).mean(axis=2), mits[8])))
    f, r, u = cam.basis()
    px = 2 * np.tan(np.radians(cam.fov_y_deg) / 2) / cam.height      # one pixel on the plane
    shifted = []
    for off in (0.5 * px * r, 0.5 * px * u):
        dd = d / np.einsum("...k,k->...", d, f)[..., None] + off
        dd /= np.linalg.norm(dd, axis=-1, keepdims=True)
        shifted.append(float(np.median(_rel(probe.lookup(dd).mean(axis=2), mits[8]))))
    print("centred", e, "half-pixel shifts", shifted)
    assert e < 0.0005
    assert min(shifted) > 3 * e
