"""Layouts: the conventions of docs/conventions.md, exact solid angles, round trips, and the two
same-scene probe pairs."""
import math

import numpy as np
import pytest
from conftest import asset, lum, run_cli, smooth_env
from pytools.probe import Probe, convert, load_probe, resample, save_probe_image

from pytools import layouts as L

RNG = np.random.default_rng(7)
DIRS = L.normalize(RNG.normal(size=(4000, 3)))
ALL = [("latlong", 32), ("angular", 32), ("sphere", 32), ("cube", 8), ("exr_cube", 8),
       ("vcross", 8), ("hcross", 8), ("faces", 8)]


def test_latlong_anchor_directions():
    u, v = L.latlong_dir_to_uv(np.array([[0, 0, 1], [1, 0, 0], [0, 0, -1], [0, 1, 0.0]]))
    assert np.allclose(u[:2], [0.5, 0.25]) and u[2] in (0.0,) and np.isclose(v[3], 0)
    assert np.allclose(L.latlong_uv_to_dir(0.5, 0.5), [0, 0, 1])


def test_angular_and_sphere_anchors():
    assert np.allclose(L.angular_dir_to_uv(np.array([0, 0, -1.0])), (0.5, 0.5))
    assert np.allclose(L.angular_dir_to_uv(np.array([0, 0, 1.0])), (0.5, 1.0))
    assert np.allclose(L.angular_dir_to_uv(np.array([1.0, 0, 0])), (0.75, 0.5))  # right = +X
    assert np.allclose(L.angular_dir_to_uv(np.array([0, 1.0, 0])), (0.5, 0.25))  # up = +Y
    assert np.allclose(L.sphere_dir_to_uv(np.array([0, 0, -1.0])), (0.5, 0.5))
    assert np.allclose(L.sphere_dir_to_uv(np.array([0, 0, 1.0])), (0.5, 1.0))
    s = 1 / math.sqrt(2)   # 90° from -Z lands at radius sin(45°)
    assert np.allclose(L.sphere_dir_to_uv(np.array([1.0, 0, 0])), (0.5 + s / 2, 0.5))


def test_gpu_cube_table():
    # face centres and the (sc, tc) = (1, 1) corner (u = v = 1: right, down) of every face
    expect = {0: (1, -1, -1), 1: (-1, -1, 1), 2: (1, 1, 1), 3: (1, -1, -1), 4: (1, -1, 1),
              5: (-1, -1, -1)}
    for f, corner in expect.items():
        c = L.cube_face_uv_to_dir(f, 0.5, 0.5)
        assert np.argmax(np.abs(c)) == f // 2 and np.sign(c[f // 2]) == (1 if f % 2 == 0 else -1)
        assert np.allclose(L.cube_face_uv_to_dir(f, 1.0, 1.0), np.array(corner) / math.sqrt(3))
    face, u, v = L.cube_dir_to_face_uv(DIRS)
    assert np.allclose(L.cube_face_uv_to_dir(face, u, v), DIRS)


def test_major_axis_ties_x_then_y_then_z():
    f, _ = L.major_axis_face(np.array([[1, 1, 1], [0, -1, 1], [-1, 0, 1.0]]))
    assert list(f) == [0, 3, 1]


@pytest.mark.parametrize("name,n", ALL)
def test_solid_angles_sum_to_4pi_and_mapping_round_trips(name, n):
    lay = L.layout_for_size(name, n)
    # exact for latlong and cubes; numerically integrated (error < 1e-4) for the discs
    assert abs(lay.solid_angles().sum() / (4 * math.pi) - 1) < (1e-12 if name not in ("angular", "sphere") else 1e-4)
    x, y, _ = lay.dir_to_pixel(DIRS)
    d2, valid = lay.pixel_to_dir(x, y)
    assert valid.all() and np.abs(d2 - DIRS).max() < 1e-9


def test_cube_texel_solid_angle_exact():
    # one whole face = 4π/6; a centre texel of a 2-texel face = a quarter face
    assert np.isclose(L.cube_texel_solid_angle(-1, -1, 1, 1), 4 * math.pi / 6)
    assert np.allclose(L.cube_face_solid_angles(2), math.pi / 6)


@pytest.mark.parametrize("to", ["cube", "exr_cube", "vcross", "hcross", "latlong", "angular",
                                "sphere"])
def test_smooth_environment_survives_any_layout(to):
    src = L.LatLong(256, 128)
    d, _ = src.texel_dirs()
    p = Probe(smooth_env(d).astype(np.float32), src)
    img, lay = convert(p, to, 32)
    q = Probe(img, lay)
    err = np.abs(q.lookup(DIRS) - smooth_env(DIRS)).max(axis=-1)
    if to in ("angular", "sphere"):
        # the disc maps squeeze the back (+Z) into the rim: bound only outside 45° of +Z
        err = err[DIRS[:, 2] < 0.7]
        assert err.max() < 0.03, err.max()
    else:
        assert err.max() < 0.02, err.max()


def test_latlong_cube_latlong_round_trip(tmp_path):
    """grace 256x128 -> cube 128 (through an EXR file) -> lat-long 256x128.
    Stated bound: two resamplings blur by about a source texel, which on an HDR probe with
    sharp lights is large per texel, so the bound is on log-luminance over |latitude| < 60°
    (near the poles the lat-long has more horizontal resolution than any cube), floored at
    5 % of the mean luminance:
    median |Δ log L| < 0.05 and correlation > 0.95; energy ∫ L dω kept to 1 %; and on a
    smooth environment the round trip (via a 64² cube) is exact to 1 % everywhere."""
    g = load_probe(asset("grace.hdr"))
    c, cl = convert(g, "cube", 128)
    save_probe_image(tmp_path / "c.exr", c, "cube")
    back, _ = convert(load_probe(tmp_path / "c.exr"), "latlong", 128)
    eps = 0.05 * lum(g.image).mean()   # grace has exact-zero texels: floor the log
    a, b = np.log(lum(g.image) + eps), np.log(lum(back) + eps)
    rows = slice(22, 106)
    assert np.corrcoef(a[rows].ravel(), b[rows].ravel())[0, 1] > 0.95
    assert np.median(np.abs(a - b)[rows]) < 0.05
    # energy (∫ L dω) is kept to 1 %
    e0 = (g.image * g.layout.solid_angles()[..., None]).sum((0, 1))
    e1 = (back * g.layout.solid_angles()[..., None]).sum((0, 1))
    assert np.abs(e1 / e0 - 1).max() < 0.01
    src = L.LatLong(256, 128)
    d, _ = src.texel_dirs()
    s = Probe(smooth_env(d).astype(np.float32), src)
    c2, cl2 = convert(s, "cube", 64)
    back2, _ = convert(Probe(c2, cl2), "latlong", 128)
    assert np.abs(back2 - smooth_env(d)).max() < 0.01


def test_shrinking_does_not_alias():
    """A 1024x512 lat-long of alternating 0 / 2 columns (the highest frequency it holds) shrunk
    to a 32² cube. Point sampling would give 0 or 2 (error 1). The area-weighted box filter
    gives 1 up to the box's own leakage where a texel spans a non-integer number of periods
    (face edges): median error < 2 %, max < 0.2, and the solid-angle mean is 1 to 0.5 %."""
    img = np.zeros((512, 1024, 3), np.float32)
    img[:, ::2] = 2.0
    out, lay = convert(Probe(img, "latlong"), "cube", 32)
    err = np.abs(out[..., 0] - 1)
    assert np.median(err) < 0.02 and err.max() < 0.2
    om = lay.solid_angles()
    assert abs((out[..., 0] * om).sum() / om.sum() - 1) < 0.005


def test_shrinking_a_sun_probe_keeps_its_energy():
    """rooitou (1k, 2 px hold 49 % of the light) -> 32² cube: ∫ L dω is kept to 1 % (a
    point-sampled shrink misses the sun altogether), and so is every face's share, against
    the same box filter done with 2x finer source sub-texels."""
    p = load_probe(asset("rooitou_park_1k.hdr"))
    small, lay = convert(p, "cube", 32)
    e0 = (p.image * p.layout.solid_angles()[..., None]).sum((0, 1))
    e1 = (small * lay.solid_angles()[..., None]).sum((0, 1))
    assert np.abs(e1 / e0 - 1).max() < 0.01
    fine = resample(p, L.GpuCube(32), split=4).reshape(6, 32, 32, 3)
    om = L.cube_face_solid_angles(32)[None, :, :, None]
    ef = (small.reshape(6, 32, 32, 3) * om).sum((1, 2))
    eg = (fine * om).sum((1, 2))
    assert (np.abs(ef - eg) / eg).max() < 0.01


def test_angular_to_cross_matches_the_real_cross():
    ang = load_probe(asset("rnl_probe.hdr"))
    cross = load_probe(asset("rnl_cross.hdr"))
    assert ang.name == "angular" and cross.name == "vcross"
    small = Probe(resample(cross, L.Cross(64, False)), L.Cross(64, False))
    img, lay = convert(ang, "vcross", 64)
    m = small.valid
    a, b = np.log(lum(img[m]) + 1e-3), np.log(lum(small.image[m]) + 1e-3)
    assert np.corrcoef(a, b)[0, 1] > 0.99
    assert np.median(np.abs(a - b)) < 0.05


@pytest.mark.parametrize("a,b", [("StageEnvLatLong.exr", "StageEnvCube.exr"),
                                 ("rnl_probe.hdr", "rnl_cross.hdr")])
def test_same_scene_pairs_agree(a, b):
    pa, pb = load_probe(asset(a)), load_probe(asset(b))
    la, lb = np.log(lum(pa.lookup(DIRS)) + 1e-3), np.log(lum(pb.lookup(DIRS)) + 1e-3)
    assert np.corrcoef(la, lb)[0, 1] > 0.99
    assert np.median(np.abs(la - lb)) < 0.03
    # a mirrored control must not match
    lm = np.log(lum(pb.lookup(DIRS * np.array([-1, 1, 1]))) + 1e-3)
    assert np.corrcoef(la, lm)[0, 1] < 0.9


def test_rotation_and_intensity():
    src = L.LatLong(64, 32)
    d, _ = src.texel_dirs()
    base = smooth_env(d).astype(np.float32)
    p = Probe(base, src, rotation_y_deg=90.0, intensity=2.0)
    # world +X sees what the unrotated probe shows at R_y(-90°)(+X) = +Z
    assert np.allclose(p.lookup(np.array([1.0, 0, 0])),
                       2 * Probe(base, src).lookup(np.array([0, 0, 1.0])))


def test_faces_layout_and_convert_cli(tmp_path):
    src = L.LatLong(128, 64)
    d, _ = src.texel_dirs()
    p = Probe(smooth_env(d).astype(np.float32), src)
    save_probe_image(tmp_path / "env.exr", p.image, "latlong")
    r = run_cli("convert", tmp_path / "env.exr", "--to", "faces", "--size", "16",
                tmp_path / "f_{face}.hdr")
    assert r.returncode == 0, r.stderr
    q = load_probe(tmp_path / "f_{face}.hdr")
    assert q.name == "faces"
    assert np.abs(q.lookup(DIRS) - smooth_env(DIRS)).max() < 0.03
    r = run_cli("convert", tmp_path / "env.exr", "--to", "exr_cube", "--size", "16",
                tmp_path / "strip.exr")
    assert r.returncode == 0, r.stderr
    s = load_probe(tmp_path / "strip.exr")
    assert s.name == "exr_cube"
    assert np.abs(s.lookup(DIRS) - smooth_env(DIRS)).max() < 0.03


# The renderer's layout variants and the pytools layout of the same convention.
RENDERER_TO_PYTOOLS = {"LatLong": "latlong", "Angular": "angular", "Sphere": "sphere",
                       "VerticalCross": "vcross", "HorizontalCross": "hcross",
                       "Strip": "exr_cube", "Faces": "faces"}


def test_every_layout_name_the_renderer_parses_is_known_here():
    """The names come from the renderer's own table of the names its parser accepts
    (src/probe/layout.rs `Layout::BY_NAME`, read by `Layout::parse`, exported by `ibl schema`
    as `layouts`; also the scene schema's probe.layout choices), so a name added there and not
    here fails this test."""
    from pytools import schema
    arms = sorted(schema.layouts().items())
    assert len(arms) >= 7, arms
    assert sorted(n for n, _ in arms) == sorted(schema.choices("probe", "layout"))
    for name, variant in arms:
        assert L.canonical_layout(name) == RENDERER_TO_PYTOOLS[variant], (name, variant)
