"""References: the brute-force renderer model (analytic cases) and Mitsuba 3 (orientation of its
environment map, agreement with the brute force)."""
import math

import numpy as np
import pytest
from conftest import asset, model, lum, run_cli, write_scene
from pytools.probe import load_probe
from pytools.scene import load_scene

from pytools import io as pio
from pytools import layouts as L
from pytools import reference as ref

SPHERE = {"shape": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "chalk"}


def test_constant_environment_diffuse_and_mirror(tmp_path):
    L0 = [0.5, 1.0, 1.5]
    s = write_scene(tmp_path / "s.toml", color=L0, objects=[
        dict(SPHERE, center=[-1.1, 0.0, 0.0]), dict(SPHERE, center=[1.1, 0.0, 0.0],
                                                    material="mirror")],
        camera={"width": 48, "height": 32})
    img, mask = ref.render_bruteforce(load_scene(s))
    assert mask.sum() > 200
    left = mask.astype(bool) & (np.arange(48)[None, :] < 24)
    right = mask.astype(bool) & (np.arange(48)[None, :] >= 24)
    assert np.allclose(img[left], 0.8 * np.array(L0), rtol=1e-3)   # diffuse ⊗ E/π = 0.8 L
    assert np.allclose(img[right], L0, rtol=1e-6)                   # mirror sees L
    assert np.allclose(img[~mask.astype(bool)], L0)                 # background


def test_camera_convention_row0_on_top_x_to_the_right(tmp_path):
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1], objects=[
        dict(SPHERE, center=[1.0, 0.7, 0.0], radius=0.3)])
    _, mask = ref.render_bruteforce(load_scene(s))
    j, i = np.nonzero(mask)
    assert i.mean() > 16 and j.mean() < 16       # +X right, +Y up (row 0 on top)


def test_lights_and_reflectivity_mix(tmp_path):
    extra = ('[[materials]]\nname = "mix"\ndiffuse = [0.5, 0.5, 0.5]\nspecular = [0.0, 0.0, 0.0]'
             '\nreflectivity = 0.25\n[[lights]]\nkind = "directional"\n'
             'direction = [0.0, 0.0, -1.0]\ncolor = [2.0, 2.0, 2.0]\n')
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1], objects=[dict(SPHERE, material="mix")],
                    extra=extra, camera={"width": 33, "height": 33})
    img, _ = ref.render_bruteforce(load_scene(s))
    c = img[16, 16]   # sphere centre: n = l = +Z
    # (1 - r) (diffuse ⊗ c (n·l) + diffuse ⊗ E/π) + r L_env = 0.75 (0.5·2 + 0.5·1) + 0.25·1
    assert np.allclose(c, 0.75 * (1.0 + 0.5) + 0.25, rtol=1e-3)


def test_probe_background_and_rotation(tmp_path):
    p = asset("pisa.hdr")
    s = write_scene(tmp_path / "s.toml", probe=str(p), rotation=40.0, intensity=2.0)
    sc = load_scene(s)
    img, mask = ref.render_bruteforce(sc)
    assert mask.sum() == 0
    probe = load_probe(p)
    d = sc.camera.rays(1)[:, :, 0]
    want = 2.0 * probe.lookup(d @ L.rot_y(-40.0).T)
    assert np.allclose(img, want, rtol=1e-5)


def test_glb_box_brute_force(tmp_path):
    box = model("Box.glb")
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1], objects=[
        {"shape": "gltf", "path": str(box), "translation": [0.0, 0.0, 0.0],
         "rotation_deg": [0.0, 0.0, 0.0], "scale": [1.0, 1.0, 1.0], "material": "chalk"}])
    img, mask = ref.render_bruteforce(load_scene(s))
    # a unit cube seen face-on from z = 4: 1 / (2 · 3.5 · tan(17.5°)) of the height
    side = 32 / (2 * 3.5 * math.tan(math.radians(17.5)))
    assert abs(mask.sum() - side * side) < 4 * side
    assert np.allclose(img[mask > 0], 0.8, rtol=1e-3)


def _axis_views():
    return [((1, 0, 0), (0, 1, 0)), ((-1, 0, 0), (0, 1, 0)), ((0, 1, 0), (0, 0, -1)),
            ((0, -1, 0), (0, 0, 1)), ((0, 0, 1), (0, 1, 0)), ((0, 0, -1), (0, 1, 0))]


@pytest.mark.parametrize("name", ["pisa", "grace"])
def test_mitsuba_environment_orientation_equals_ours(tmp_path, name):
    """The bare environment rendered by Mitsuba in the six axis views (90° FOV, 32², 16 spp,
    box pixel filter) equals our lookup averaged over each pixel, for a probe rotated by 30°:
    median |Δ log L| < 0.03 in every view (pisa: also mean |ΔL|/L < 4 %), while the mirrored
    (x -> -x) and unrotated lookups are at least 3x further off."""
    p = asset(f"{name}.hdr")
    err, err_mirror, err_unrot = [], [], []
    for k, (fwd, up) in enumerate(_axis_views()):
        s = write_scene(tmp_path / f"v{k}.toml", probe=str(p), rotation=30.0, camera={
            "position": [0.0, 0.0, 0.0], "look_at": [float(x) for x in fwd],
            "up": [float(x) for x in up], "fov_y_deg": 90.0, "width": 32, "height": 32})
        sc = load_scene(s)
        img, var = ref.render_mitsuba(sc, spp=16, progress=False)
        probe = sc.probe.load()
        d = sc.camera.rays(4)

        def logerr(other):
            return np.median(np.abs(np.log(lum(img) + 1e-3) - np.log(lum(other) + 1e-3)))
        ours = probe.lookup(d).mean(axis=2)
        err.append(logerr(ours))
        err_mirror.append(logerr(probe.lookup(d * np.array([-1.0, 1.0, 1.0])).mean(axis=2)))
        err_unrot.append(logerr(load_probe(p).lookup(d).mean(axis=2)))
        if name == "pisa":
            assert np.abs(lum(img) - lum(ours)).mean() / lum(ours).mean() < 0.04
    assert max(err) < 0.03, err
    assert min(err_mirror) > 3 * max(err), (err, err_mirror)
    # the two views along the rotation axis (±Y) only spin: check the other four
    assert min(e for k, e in enumerate(err_unrot) if k not in (2, 3)) > 3 * max(err)


def test_mitsuba_agrees_with_brute_force_on_a_convex_object(tmp_path):
    """A sphere (diffuse + 25 % mirror) under pisa, rotated: Mitsuba (64 spp) and the brute
    force (4x4 samples per pixel) agree over the eroded object mask to 3 % on average."""
    extra = ('[[materials]]\nname = "mix"\ndiffuse = [0.7, 0.5, 0.3]\nreflectivity = 0.25\n')
    s = write_scene(tmp_path / "s.toml", probe=str(asset("pisa.hdr")), rotation=60.0,
                    objects=[dict(SPHERE, center=[0.2, 0.1, 0.0], material="mix")],
                    extra=extra, camera={"position": [0.5, 0.8, 4.0]})
    sc = load_scene(s)
    a, _ = ref.render_mitsuba(sc, spp=64, progress=False)
    b, mask = ref.render_bruteforce(sc, aa=4)
    from pytools.check import erode
    m = erode(mask >= 1, 1)
    assert m.sum() > 100
    assert abs(a[m].mean() / b[m].mean() - 1) < 0.03
    assert np.median(np.abs(a[m] - b[m]) / b[m]) < 0.1


def test_reference_cli_writes_rgb_and_mask(tmp_path):
    s = write_scene(tmp_path / "s.toml", probe=str(asset("wells.hdr")),
                    objects=[SPHERE, {"shape": "plane", "center": [0.0, -1.0, 0.0],
                                      "normal": [0.0, 1.0, 0.0], "size": 4.0,
                                      "material": "chalk"}],
                    camera={"width": 24, "height": 16})
    r = run_cli("reference", s, "--out", tmp_path / "bf.exr")
    assert r.returncode == 0, r.stderr
    img, extra = pio.read_exr(tmp_path / "bf.exr", extra_channels=True)
    assert img.shape == (16, 24, 3) and "mask" in extra and extra["mask"].max() == 1
    r = run_cli("reference", s, "--out", tmp_path / "mi.exr", "--method", "mitsuba",
                "--spp", "8", "--passes", "2")
    assert r.returncode == 0, r.stderr
    assert "2/2 passes" in r.stderr                       # the progress bar
    img2 = pio.read_exr(tmp_path / "mi.exr")
    assert img2.shape == (16, 24, 3) and np.isfinite(img2).all()


def test_bad_scene_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nposition = [0, 0\n")
    r = run_cli("reference", bad, "--out", tmp_path / "o.exr")
    assert r.returncode == 2 and "bad.toml" in r.stderr and "TOML" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1],
                    objects=[{"shape": "torus", "material": "chalk"}])
    r = run_cli("reference", s, "--out", tmp_path / "o.exr")
    assert r.returncode == 2 and "torus" in r.stderr
    big = model("MetalRoughSpheresNoTextures.glb")
    s = write_scene(tmp_path / "g.toml", color=[1, 1, 1], objects=[
        {"shape": "gltf", "path": str(big), "material": "chalk"}])
    r = run_cli("reference", s, "--out", tmp_path / "o.exr")
    assert r.returncode == 2 and "mitsuba" in r.stderr


def test_glb_mesh_through_mitsuba(tmp_path):
    """glTF meshes reach Mitsuba as PLY (our .glb parser): a unit box in a constant
    environment is 0.8 L on its faces in both references."""
    box = model("Box.glb")
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1], objects=[
        {"shape": "gltf", "path": str(box), "translation": [0.0, 0.0, 0.0],
         "rotation_deg": [20.0, 30.0, 0.0], "scale": [1.0, 1.0, 1.0], "material": "chalk"}],
        camera={"width": 24, "height": 24})
    sc = load_scene(s)
    a, _ = ref.render_mitsuba(sc, spp=8, max_depth=2, progress=False)
    b, mask = ref.render_bruteforce(sc)
    from pytools.check import erode
    m = erode(mask >= 1, 1)
    assert m.sum() > 20
    assert np.allclose(b[m], 0.8, rtol=1e-3)
    assert abs(a[m].mean() - 0.8) < 0.03


def test_scene_format_extras_in_the_brute_force(tmp_path):
    """[ambient] c_amb, lambert lighting, point-light attenuation, [render] diffuse = "none"
    and background = false (docs/scene-format.md)."""
    extra = ('[ambient]\ncolor = [0.5, 0.5, 0.5]\n[render]\ndiffuse = "none"\n'
             'background = false\n[[materials]]\nname = "amb"\nambient = [0.2, 0.4, 0.6]\n'
             'diffuse = [0.5, 0.5, 0.5]\nspecular = [1.0, 1.0, 1.0]\nlighting = "lambert"\n'
             '[[lights]]\nkind = "point"\nposition = [0.0, 0.0, 3.0]\ncolor = [4.0, 4.0, 4.0]\n'
             'attenuation = [1.0, 0.0, 1.0]\n')
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1], objects=[dict(SPHERE, material="amb")],
                    extra=extra, camera={"width": 33, "height": 33})
    img, mask = ref.render_bruteforce(load_scene(s))
    # centre: ambient 0.5·m_amb + diffuse · 4 / (1 + 2²) · (n·l = 1); no IBL diffuse, no specular
    assert np.allclose(img[16, 16], 0.5 * np.array([0.2, 0.4, 0.6]) + 0.5 * 4 / 5, rtol=1e-3)
    assert np.all(img[mask == 0] == 0)   # no background


def test_gltf_materials_are_converted(tmp_path):
    """A glTF material is lighting "pbr" with the file's factors, as the renderer reads it
    (src/scene/gltf_material.rs), and keeps its JSON for the textured reference."""
    box = model("Box.glb")
    s = write_scene(tmp_path / "s.toml", color=[1, 1, 1], objects=[
        {"shape": "gltf", "path": str(box)}])
    sc = load_scene(s)
    g = sc.objects[0].material
    from pytools.scene import load_glb
    gm = load_glb(box).materials[0]["pbrMetallicRoughness"]
    b = np.asarray(gm["baseColorFactor"][:3])
    m = gm.get("metallicFactor", 1.0)
    assert g.lighting == "pbr" and np.allclose(g.base_color, b) and g.metallic == m
    assert g.roughness == gm.get("roughnessFactor", 1.0) and g.gltf is not None
    assert np.allclose(g.diffuse, b * (1 - m))   # the brute-force path's Phong reading
    assert g.name.startswith("Box/")


def test_the_mitsuba_reference_reads_gltf_textures(tmp_path):
    """TextureCoordinateTest under a white sky: its four quadrants are yellow, orange, blue and
    green only through the base-colour texture (its factors are white), and the path-traced
    quadrants are within 10 % of the renderer's luminance (measured 1-4 %)."""
    pytest.importorskip("mitsuba", reason="mitsuba is not installed")
    from test_renderer import render
    s = tmp_path / "s.toml"   # framed: no camera position
    s.write_text('[camera]\nwidth = 64\nheight = 64\n[probe]\ncolor = [1.0, 1.0, 1.0]\n'
                 f'[[objects]]\nshape = "gltf"\npath = "{model("TextureCoordinateTest.glb")}"\n')
    sc = load_scene(s)
    img, _ = ref.render_mitsuba(sc, spp=32, progress=False)
    ours = render(s, tmp_path / "ours")[..., :3]
    q = {"yellow": (20, 20), "orange": (20, 44), "blue": (44, 20), "green": (44, 44)}
    luma = np.array([0.2126, 0.7152, 0.0722])
    for name, (r, c) in q.items():
        px = img[r - 2:r + 3, c - 2:c + 3].reshape(-1, 3).mean(axis=0)
        mine = ours[r - 2:r + 3, c - 2:c + 3].reshape(-1, 3).mean(axis=0)
        R, G, B = px
        assert {"yellow": R > B and G > B, "orange": R > G > B, "blue": B > R and B > G,
                "green": G > R and G > B}[name], (name, px)
        assert abs(px @ luma / (mine @ luma) - 1) < 0.10, (name, px, mine)


@pytest.mark.parametrize("lighting", ["phong", "blinn-phong"])
def test_mitsuba_phong_like_lobe_matches_the_renderers_highlight(tmp_path, lighting):
    """Specular under a directional light (the renderer applies specular to lights only): the
    Phong-like Beckmann lobe (see reference.phong_like) gives the same mean over the sphere to
    3 % (measured 0.1-0.9 % at 256 spp)."""
    extra = (f'[[materials]]\nname = "x"\ndiffuse = [0.5, 0.4, 0.3]\nspecular = [0.5, 0.5, 0.5]'
             f'\nshininess = 32.0\nlighting = "{lighting}"\n[[lights]]\nkind = "directional"\n'
             'direction = [-0.3, -0.5, -1.0]\ncolor = [2.0, 2.0, 2.0]\n')
    s = write_scene(tmp_path / "s.toml", probe=str(asset("pisa.hdr")),
                    objects=[dict(SPHERE, material="x")], extra=extra)
    sc = load_scene(s)
    a, _ = ref.render_mitsuba(sc, spp=64, progress=False)
    b, mask = ref.render_bruteforce(sc, aa=4)
    from pytools.check import erode
    m = erode(mask >= 1, 1)
    assert abs(a[m].mean() / b[m].mean() - 1) < 0.03
