"""Light-probe acquisition: bracketed exposures -> radiance map (pytools assemble) and mirror
balls -> lat-long (pytools unwrap). Bounds: docs/acquisition.md."""
import json

import numpy as np
import pytest
from conftest import REPO, lum, run_cli, smooth_env
from PIL import Image

from pytools import acquisition as A
from pytools import unwrap as U
from pytools.io import read_hdr, read_image, write_image
from pytools.layouts import LatLong
from pytools.probe import Probe, convert

MEMORIAL = REPO / "assets" / "exposures" / "memorial"   # decimated 4x, see assets/CREDITS.md


def _down(a, k):
    h, w = a.shape[0] // k * k, a.shape[1] // k * k
    return a[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


@pytest.fixture(scope="module")
def sim():
    """St Fagans (256x128) photographed by the simulated camera: 7 exposures 2 stops apart."""
    truth = _down(read_image(REPO / "assets" / "probes" / "st_fagans_interior_1k.hdr")
                  .astype(np.float64), 4)
    times = 2.5e-3 * 4.0 ** np.arange(7)
    Z = A.simulate_exposures(truth, times, seed=1)
    return truth, times, Z, A.well_exposed(Z)


# --------------------------------------------------------------------------------------------
# assemble: accuracy
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("method", ["robertson", "debevec"])
def test_simulated_camera_ground_truth(sim, method):
    truth, times, Z, well = sim
    assert well.mean() > 0.99
    r = A.assemble_arrays(Z, times, method=method)
    e = A.luminance_error(r["radiance"], truth, well)
    # measured: robertson 0.467 % / 1.13 %, debevec 0.496 % / 1.21 %
    assert e["median"] <= 0.007 and e["p90"] <= 0.018, e
    true_g = np.stack([A.camera_inverse_log(c) for c in range(3)])
    assert np.abs(r["g"] - true_g)[:, 10:246].mean() < 0.012


def test_beats_opencv_on_the_same_input(sim):
    cv2 = pytest.importorskip("cv2")
    truth, times, Z, well = sim
    ours = A.luminance_error(A.assemble_arrays(Z, times)["radiance"], truth, well)
    imgs = [np.ascontiguousarray(z[..., ::-1]) for z in Z]
    t = times.astype(np.float32)
    resp = cv2.createCalibrateDebevec().process(imgs, t)
    hdr = cv2.createMergeDebevec().process(imgs, t, resp)[..., ::-1]
    cv = A.luminance_error(hdr, truth, well)
    assert ours["median"] < cv["median"] and ours["p90"] < cv["p90"], (ours, cv)


def _memorial_error(out_exr):
    ref = read_hdr(MEMORIAL / "memorial.hdr")
    frames = [np.asarray(Image.open(p).convert("RGB")) for p in sorted(MEMORIAL.glob("*.png"))]
    blue = np.any([np.all(f == (0, 0, 255), axis=-1) for f in frames], axis=0)
    return A.luminance_error(read_image(out_exr), ref, ~blue)


def test_memorial_agrees_with_debevecs_radiance_map(tmp_path):
    out = tmp_path / "memorial.exr"
    p = run_cli("assemble", "--list", MEMORIAL / "memorial.hdr_image_list.txt",
                "--mask-color", "0,0,255", "--out", out, "--response-out", tmp_path / "g.json",
                "--plot", tmp_path / "g.png")
    assert p.returncode == 0, p.stderr
    e = _memorial_error(out)
    assert e["median"] <= 0.025, e          # measured 1.90 % here, 1.85 % at full size
    g = json.loads((tmp_path / "g.json").read_text())
    assert len(g["g"]) == 3 and all(len(row) == 256 for row in g["g"])
    assert all(np.all(np.diff(row) > 0) for row in g["g"])
    assert g["g"][1][128] == 0.0 and min(g["codes_seen"][1]) > 0
    assert (tmp_path / "g.png").stat().st_size > 1000


def test_memorial_debevec_response_too(tmp_path):
    files, times = A.parse_exposure_list(MEMORIAL / "memorial.hdr_image_list.txt")
    r = A.assemble_files(files, times, out=tmp_path / "m.exr", mask_color=(0, 0, 255),
                         method="debevec", align=True)
    assert r["offsets"] == [(0, 0)] * 16            # the scans were registered by the authors
    assert _memorial_error(tmp_path / "m.exr")["median"] <= 0.025   # measured 2.05 %


def test_mask_colour_is_ignored(sim):
    truth, times, Z, well = sim
    colour = (10, 200, 77)        # any colour (pure blue would be clipped in R, G and B anyway)
    painted = Z.copy()
    painted[3, 40:60, 100:140] = colour               # a patch in one frame
    valid = ~np.all(painted == colour, axis=-1)
    masked = A.assemble_arrays(painted, times, valid)["radiance"]
    bare = A.assemble_arrays(painted, times)["radiance"]
    patch = np.zeros(well.shape, bool)
    patch[40:60, 100:140] = True

    def patch_error(rad):   # one scale from outside the patch, the error inside it
        s = A.luminance_error(rad, truth, well & ~patch)["scale"]
        return np.median(np.abs(s * lum(rad[patch]) - lum(truth[patch])) / lum(truth[patch]))
    assert patch_error(masked) < 0.01 and patch_error(bare) > 0.05


def test_alignment_undoes_integer_shifts(sim):
    truth, times, Z, well = sim
    shifts = [(3, -2), (0, 0), (-4, 1), (0, 0), (2, 5), (-1, -3), (5, 0)]
    shot = np.stack([A._shifted(z, dx, dy, 0) for z, (dx, dy) in zip(Z, shifts)])
    valid = np.stack([A._shifted(np.ones(Z.shape[1:3], bool), dx, dy, False)
                      for dx, dy in shifts])
    al, val, offs = A.align_exposures(shot, valid, max_shift=16)
    ref = shifts[len(shifts) // 2]
    assert offs == [(ref[0] - dx, ref[1] - dy) for dx, dy in shifts]
    r = A.assemble_arrays(al, times, val)["radiance"]
    core = np.zeros(well.shape, bool)
    core[12:-12, 12:-12] = True
    moved = np.roll(np.roll(truth, ref[1], axis=0), ref[0], axis=1)
    e = A.luminance_error(r, moved, well & core & val.all(axis=0))
    assert e["median"] < 0.007


def test_shooting_list(tmp_path):
    (tmp_path / "list.txt").write_text(
        "# Number of Images\n3\n# Filename 1/shutter f/stop gain ND\n"
        "a.png 100 8 0 0\nb.png 25 8 0 0  # a comment\nc.png 100 4 3 0\n")
    files, t = A.parse_exposure_list(tmp_path / "list.txt")
    assert [f.name for f in files] == ["a.png", "b.png", "c.png"]
    assert files[0].parent == tmp_path
    # c: 1/100 s at f/4 (4x the light of f/8) and +3 dB (2x)
    assert np.allclose(t, [0.01, 0.04, 0.08])
    (tmp_path / "bad.txt").write_text("4\na.png 100\nb.png 50\n")
    with pytest.raises(A.ToolError, match="says 4 images but lists 2"):
        A.parse_exposure_list(tmp_path / "bad.txt")


# --------------------------------------------------------------------------------------------
# assemble: bad input, one line and exit 2
# --------------------------------------------------------------------------------------------

def _write_pngs(folder, frames):
    paths = []
    for k, f in enumerate(frames):
        p = folder / f"f{k}.png"
        Image.fromarray(np.ascontiguousarray(f)).save(p)
        paths.append(p)
    return paths


def _one_line_error(p, *words):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    for w in words:
        assert w in lines[0], lines[0]


def test_bad_input(tmp_path, sim):
    Z = sim[2][:3, :32, :48]
    paths = _write_pngs(tmp_path, Z)
    out = tmp_path / "o.exr"
    small = tmp_path / "small.png"
    Image.fromarray(np.ascontiguousarray(Z[0, :16])).save(small)
    _one_line_error(run_cli("assemble", paths[0], small, "--times", "1", "2", "--out", out),
                    "small.png", "differs")
    _one_line_error(run_cli("assemble", paths[0], tmp_path / "nope.png", "--times", "1", "2",
                            "--out", out), "nope.png", "no such file")
    _one_line_error(run_cli("assemble", *paths, "--times", "1", "1/4", "--out", out),
                    "3 images but 2 exposure times")
    sat = _write_pngs(tmp_path, np.full((3, 8, 8, 3), 255, np.uint8))
    _one_line_error(run_cli("assemble", *sat, "--times", "1", "2", "4", "--out", out),
                    "saturated")
    _one_line_error(run_cli("assemble", *paths, "--out", out), "no --times")
    _one_line_error(run_cli("assemble", *paths, "--times", "1", "2", "4", "--out",
                            tmp_path / "o.png"), "o.png", "unsupported output format")
    assert not out.exists()


# --------------------------------------------------------------------------------------------
# unwrap
# --------------------------------------------------------------------------------------------

H = 64


@pytest.fixture(scope="module")
def env():
    lay = LatLong(2 * H, H)
    d, _ = lay.texel_dirs()
    img = smooth_env(d).astype(np.float32)
    return img, d, Probe(img, "latlong")


def _rel(a, b):
    return np.abs(a - b).mean(axis=-1) / b.mean(axis=-1)


def test_rendered_ball_unwraps_to_its_probe(env):
    img, d, probe = env
    ball = U.render_mirror_ball(probe, 256)            # ray traced, camera 10^4 radii away
    out = U.unwrap([U.BallView(ball)], size=H)
    e = _rel(out, img)
    from_singular = np.degrees(np.arccos(np.clip(d[..., 2], -1, 1)))
    # measured medians per 30° band from the singular direction: 0.075, 0.022, 0.017, ... %
    assert np.median(e[from_singular < 30]) < 0.002
    assert np.median(e[from_singular >= 30]) < 0.0005
    # read as a sphere map (no left-right flip) the photo would come out mirrored
    mirrored = U.unwrap([U.BallView(ball, photo=False)], size=H)
    assert np.median(_rel(mirrored, img)) > 0.05
    # and a sphere-map image from `convert` unwraps with photo=False
    sph, _ = convert(probe, "sphere", 256)
    back = U.unwrap([U.BallView(sph, photo=False)], size=H)
    assert np.median(_rel(back, img)[from_singular >= 30]) < 0.001


def test_perspective_correction(env):
    img, d, probe = env
    ball = U.render_mirror_ball(probe, 256, distance=20)
    far = np.degrees(np.arccos(np.clip(d[..., 2], -1, 1))) >= 30
    plain = np.median(_rel(U.unwrap([U.BallView(ball)], size=H), img)[far])
    fixed = np.median(_rel(U.unwrap([U.BallView(ball, distance=20)], size=H), img)[far])
    assert plain > 0.004 and fixed < 0.0005


def _blob(ball, rho=0.2):
    n = ball.shape[0]
    c = (np.arange(n) + 0.5) / n * 2 - 1
    yy, xx = np.meshgrid(c, c, indexing="ij")
    out = ball.copy()
    out[np.hypot(xx, yy) < rho] = 0.0          # the camera and photographer, painted black
    return out


def test_two_views_remove_the_photographer(env):
    img, d, probe = env
    b1 = _blob(U.render_mirror_ball(probe, 256, yaw_deg=0.0))
    b2 = _blob(U.render_mirror_ball(probe, 256, yaw_deg=90.0))
    one = _rel(U.unwrap([U.BallView(b1)], size=H), img)
    two = _rel(U.unwrap([U.BallView(b1), U.BallView(b2, yaw_deg=90.0)], size=H), img)
    cam1 = np.degrees(np.arccos(np.clip(-d[..., 2], -1, 1))) < 15     # world -Z
    cam2 = np.degrees(np.arccos(np.clip(-d[..., 0], -1, 1))) < 15     # R_y(90°)(-Z) = -X
    assert np.median(one[cam1]) > 0.9                   # the blob is there with one view
    assert one[cam2].max() < 0.01                         # (view 1 sees -X well)
    assert two[cam1].max() < 0.002 and two[cam2].max() < 0.002
    assert two.max() < 0.005 and np.median(two) < 0.0005


def _photo_with_ball(probe, cx, cy, r, shape=(300, 400)):
    ball = U.render_mirror_ball(probe, 256)
    bg = np.random.default_rng(0).uniform(0.2, 0.6, shape + (3,)).astype(np.float32)
    yy, xx = np.meshgrid(np.arange(shape[0]) + 0.5, np.arange(shape[1]) + 0.5, indexing="ij")
    a, b = (xx - cx) / r, (yy - cy) / r
    inside = np.hypot(a, b) < 1
    samp = U._bilinear(ball, (a + 1) / 2 * 256, (b + 1) / 2 * 256)
    return np.where(inside[..., None], samp, bg).astype(np.float32)


def test_find_ball_and_cli(env, tmp_path):
    img, d, probe = env
    cx, cy, r = 173.3, 141.7, 80.4
    photo = _photo_with_ball(probe, cx, cy, r)
    fx, fy, fr = U.find_ball(photo)
    assert abs(fx - cx) < 0.5 and abs(fy - cy) < 0.5 and abs(fr - r) < 0.5
    write_image(tmp_path / "photo.exr", photo)
    p = run_cli("unwrap", tmp_path / "photo.exr", "--out", tmp_path / "ll.exr", "--size", H,
                "--find-ball")
    assert p.returncode == 0, p.stderr
    out = read_image(tmp_path / "ll.exr")
    assert out.shape == (H, 2 * H, 3)
    far = np.degrees(np.arccos(np.clip(d[..., 2], -1, 1))) >= 30
    assert np.median(_rel(out, img)[far]) < 0.005
    _one_line_error(run_cli("unwrap", tmp_path / "photo.exr", "--out", tmp_path / "x.exr"),
                    "not a square crop")
    _one_line_error(run_cli("unwrap", tmp_path / "missing.exr", "--out", tmp_path / "x.exr"),
                    "missing.exr")


def test_unwrap_cli_two_views(env, tmp_path):
    img, d, probe = env
    for yaw in (0, 90):
        write_image(tmp_path / f"b{yaw}.exr",
                    _blob(U.render_mirror_ball(probe, 128, yaw_deg=yaw)))
    p = run_cli("unwrap", tmp_path / "b0.exr", "--second", tmp_path / "b90.exr",
                "--second-yaw-deg", 90, "--out", tmp_path / "m.hdr", "--size", 32)
    assert p.returncode == 0, p.stderr
    m = read_image(tmp_path / "m.hdr")
    lay = LatLong(64, 32)
    dd, _ = lay.texel_dirs()
    assert np.max(_rel(m, smooth_env(dd))) < 0.02           # RGBE rounding is ~0.4 %


def test_gsolve_equals_the_papers_dense_least_squares():
    rng = np.random.default_rng(0)
    N, P, lam = 60, 5, 40.0
    E = np.exp(rng.uniform(-6, 3, N))
    t = 0.01 * 4.0 ** np.arange(P)
    Zs = np.clip(np.round(255 * A.camera_response(E[:, None] * t, 1)), 0, 255).astype(int)
    rows = np.zeros((N * P + 1 + 254, 256 + N))
    b = np.zeros(len(rows))
    k = 0
    for i in range(N):
        for j in range(P):
            w = A.hat_weight(Zs[i, j])
            rows[k, Zs[i, j]], rows[k, 256 + i], b[k] = w, -w, w * np.log(t[j])
            k += 1
    rows[k, 128] = 1.0
    for z in range(1, 255):
        w = lam * A.hat_weight(z)
        rows[k + z, z - 1:z + 2] = (w, -2 * w, w)
    x = np.linalg.lstsq(rows, b, rcond=None)[0]
    g, ln_e = A.gsolve(Zs, np.log(t), lam)
    assert np.abs(g - x[:256]).max() < 1e-8 and np.abs(ln_e - x[256:]).max() < 1e-8
