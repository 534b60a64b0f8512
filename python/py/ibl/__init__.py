"""The ibl renderer in process (docs/python.md).

    import ibl
    scene = ibl.Scene.load("assets/default.toml").set("render.msaa", 1)
    with ibl.Renderer(scene, size=(320, 180)) as r:
        f = r.render()
        f.hdr      # (H, W, 3) float32: frame.exr's linear radiance
        f.post     # (H, W, 3) float32: the post chain's display-linear result (post.exr)
        f.display  # (H, W, 3) uint8: frame.png's pixels
        f.info     # frame.json as a dict
        f.save("out/frame")   # the files `ibl render` writes, byte for byte

The scene is parsed, rendered and written by the Rust library (`ibl._native`); pixels come
straight from the GPU readback as numpy views of their bytes, and errors raise `ibl.Error`
with the CLI's one-line message.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple, Union

import numpy as np

from . import _native
from ._native import Error

__all__ = ["Error", "Scene", "Renderer", "Frame", "bake", "schema", "toml_value"]

PathLike = Union[str, os.PathLike]


def toml_value(value: Any) -> str:
    """A Python value as a TOML literal (bool, int, float, str, list or dict of them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, np.integer, np.floating)):
        x = value.item() if isinstance(value, np.generic) else value
        if isinstance(x, float) and x != x:
            raise Error(f"{value!r} is not a number TOML can hold")
        return repr(x)  # 1e+20, inf: TOML's own spellings
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items()) + "}"
    raise Error(f"cannot write {type(value).__name__} {value!r} as a TOML value")


class Scene:
    """A scene file's text, where it stands (relative paths in it are relative to its folder)
    and `TABLE.KEY=VALUE` overrides, as `ibl render --set` takes them. Checked at every step."""

    def __init__(self, text: str, path: PathLike, sets: Optional[List[str]] = None):
        self.text = text
        self.path = str(path)
        self.sets: List[str] = list(sets or [])
        _native.check_scene(self.text, self.path, self.sets)

    @classmethod
    def load(cls, path: PathLike) -> "Scene":
        """Read a scene file (`ibl.Error` names the file and the problem)."""
        return cls(_native.read_scene(str(path)), path)

    @classmethod
    def from_dict(cls, table: Dict[str, Any], base_dir: PathLike = ".") -> "Scene":
        """A scene from nested dicts, as its TOML would parse (`{"camera": {...}, "objects":
        [{...}]}`); relative paths are relative to `base_dir`."""
        text = _native.json_to_toml(json.dumps(table))
        return cls(text, Path(base_dir) / "<dict>.toml")

    def set(self, key: str, value: Any) -> "Scene":
        """Override `TABLE.KEY` (`render.msaa`, `objects[0].exact`) and return the scene."""
        sets = self.sets + [f"{key}={toml_value(value)}"]
        _native.check_scene(self.text, self.path, sets)
        self.sets = sets
        return self

    def to_toml(self) -> str:
        """The scene with its overrides, written as the desktop app's "Save scene" writes it."""
        return _native.scene_to_toml(self.text, self.path, self.sets)

    def __repr__(self) -> str:
        return f"Scene({self.path!r}, sets={self.sets!r})"


def _rgb_f32(raw: bytes, h: int, w: int) -> np.ndarray:
    return np.frombuffer(raw, dtype=np.float32).reshape(h, w, 4)[:, :, :3]


class Frame:
    """One rendered frame (arrays are read-only views of the readback)."""

    def __init__(self, native: "_native.NativeFrame"):
        self._native = native
        self.width: int = native.width
        self.height: int = native.height
        self._info: Optional[Dict[str, Any]] = None

    @property
    def hdr(self) -> np.ndarray:
        """(H, W, 3) float32 linear radiance, rows top down: what frame.exr holds."""
        return _rgb_f32(self._native.hdr_bytes(), self.height, self.width)

    @property
    def post(self) -> np.ndarray:
        """(H, W, 3) float32: the post chain's display-linear result (post.exr)."""
        return _rgb_f32(self._native.post_bytes(), self.height, self.width)

    @property
    def display(self) -> np.ndarray:
        """(H, W, 3) uint8 sRGB: frame.png's pixels."""
        return np.frombuffer(self._native.display_bytes(), dtype=np.uint8).reshape(self.height, self.width, 3)

    @property
    def info(self) -> Dict[str, Any]:
        """frame.json as a dict."""
        if self._info is None:
            self._info = json.loads(self._native.info_json())
        return self._info

    @property
    def stages(self) -> Dict[str, np.ndarray]:
        """The post chain's intermediate images (`Renderer(..., stages=True)`), RGBA float32."""
        return {n: np.frombuffer(b, dtype=np.float32).reshape(h, w, 4) for n, w, h, b in self._native.stages()}

    def save(self, folder: PathLike, stem: str = "frame") -> List[Path]:
        """Write frame.exr, post.exr, frame.png and frame.json into `folder`, as `ibl render`."""
        return [Path(p) for p in self._native.save(str(folder), stem)]

    def __repr__(self) -> str:
        return f"Frame({self.width}x{self.height})"


class Renderer:
    """A scene on the GPU. The device, the probe's environment, the bake caches and the
    pipelines stay alive across calls; `size=(w, h)` overrides the camera's, as `--width
    --height`."""

    def __init__(self, scene: Union[Scene, PathLike], size: Optional[Tuple[int, int]] = None,
                 stages: bool = False):
        self.scene = scene if isinstance(scene, Scene) else Scene.load(scene)
        self.size = None if size is None else (int(size[0]), int(size[1]))
        self._native: Optional[_native.NativeRenderer] = _native.NativeRenderer(
            self.scene.text, self.scene.path, self.scene.sets, self.size, stages)
        #: What the last `update` did: "in place" or "rebuilt" (None before one).
        self.last_update: Optional[str] = None

    def _r(self) -> "_native.NativeRenderer":
        if self._native is None:
            raise Error("the renderer is closed")
        return self._native

    @property
    def adapter(self) -> str:
        return self._r().adapter()

    @property
    def fps(self) -> float:
        return self._r().fps

    @fps.setter
    def fps(self, value: float) -> None:
        self._r().fps = float(value)

    def render(self, frame: Optional[int] = None) -> Frame:
        """Frame `frame` of the scene's animation (time frame / fps), or the next one."""
        if frame is not None and frame < 0:
            raise Error(f"frame must be 0 or more, got {frame}")
        return Frame(self._r().render(frame))

    def frames(self, n: int, fps: Optional[float] = None) -> Iterator[Frame]:
        """The next `n` frames, as `ibl render --frames n --fps fps` renders them."""
        if n < 1:
            raise Error(f"n must be at least 1, got {n}")
        if fps is not None:
            self.fps = fps
        for _ in range(n):
            yield self.render()

    def bench(self, frames: int = 20, read_back: bool = False) -> Dict[str, Any]:
        """`ibl bench`'s report over `frames` frames."""
        return json.loads(self._r().bench(int(frames), bool(read_back)))

    def update(self, key: Union[str, Dict[str, Any]], value: Any = None) -> "Renderer":
        """Change one key (`update("render.msaa", 1)`) or several at once (`update({"post.ev":
        1.0, "materials[0].roughness": 0.5})`); the next frame is frame 0 of the changed scene,
        as a new Renderer's would be, bit for bit. What is rebuilt is what the change
        invalidates: live values (the camera, lights, material factors, `[post]`) are taken in
        place, and the frames start over ("in place"); any other change loads the scene again
        on the same device, reusing the decoded probe, the environment and the compiled
        pipelines where they still hold ("rebuilt"). `last_update` says which it was."""
        changes = key if isinstance(key, dict) else {key: value}
        if not changes:
            return self
        scene = Scene(self.scene.text, self.scene.path, self.scene.sets)
        for k, v in changes.items():
            scene.set(k, v)
        self.last_update = self._r().update(scene.text, scene.path, scene.sets, self.size)
        self.scene = scene
        return self

    def resolved_toml(self) -> str:
        """The scene as the renderer reads it: `quality = "auto"`'s and the rules' choices applied."""
        return self._r().resolved_toml()

    def close(self) -> None:
        """Free the GPU resources now (they are freed anyway when the renderer is collected)."""
        self._native = None

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def bake(scene: Union[Scene, PathLike]) -> Dict[str, Any]:
    """What `ibl bake` does: the scene's occlusion (and local light) baked or found in the
    cache. The bake report."""
    s = scene if isinstance(scene, Scene) else Scene.load(scene)
    return json.loads(_native.bake(s.text, s.path, s.sets))


def schema() -> Dict[str, Any]:
    """The scene format's JSON schema (`ibl schema`)."""
    return json.loads(_native.schema())


# The layouts as pytools names them (pytools/pytools/layouts.py) → the renderer's names.
_LAYOUTS = {"cube": "faces", "faces": "faces", "exr_cube": "strip"}


def prefilter(image: np.ndarray, layout: str, levels: List[Tuple[str, float, int, int]],
              base_size: int, irradiance_size: Optional[int] = None,
              rotation_y_deg: float = 0.0, intensity: float = 1.0
              ) -> Tuple[List[np.ndarray], Optional[np.ndarray]]:
    """The renderer's prefilters on the GPU (src/ibl/ladder.rs): `image` (H, W, 3) linear
    radiance in `layout`, resampled onto a radiance cube of face `base_size`, then each level
    `(lobe, parameter, face, samples)` — `("mirror", 0, N, 0)`, `("ggx", roughness, N, samples)`
    or `("phong", shininess, N, samples)` — and the irradiance cube E(n) of face
    `irradiance_size` if given. Returns (6N, N, 3) float32 GPU cube strips."""
    img = np.ascontiguousarray(np.asarray(image, dtype=np.float32)[..., :3])
    h, w = img.shape[:2]
    strips, irr = _native.prefilter(img.tobytes(), w, h, _LAYOUTS.get(layout, layout),
                                    float(rotation_y_deg), float(intensity), int(base_size),
                                    [(str(k), float(p), int(n), int(s)) for k, p, n, s in levels],
                                    irradiance_size)

    def strip(raw: bytes) -> np.ndarray:
        n = int(round((len(raw) // 96) ** 0.5))        # 6 faces × n² texels × 16 bytes
        return np.frombuffer(raw, dtype=np.float32).reshape(6 * n, n, 4)[..., :3]
    return [strip(s) for s in strips], (strip(irr) if irr is not None else None)
