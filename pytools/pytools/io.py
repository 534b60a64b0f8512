"""Image I/O: Radiance .hdr (RGBE, flat and RLE) and OpenEXR (via the official `OpenEXR` package).

Every image is a float32 numpy array of shape (H, W, 3), row 0 at the top, linear radiance.
Every failure raises :class:`ToolError` with a one-line message that names the file.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


class ToolError(Exception):
    """An error the command line reports as one line on stderr (exit code 2)."""


# --------------------------------------------------------------------------------------------
# Radiance RGBE (.hdr / .pic)
# --------------------------------------------------------------------------------------------

def _rgbe_to_float(rgbe: np.ndarray) -> np.ndarray:
    """(…, 4) uint8 RGBE -> (…, 3) float32, as stb_image / the `image` crate: m · 2^(e − 136)."""
    e = rgbe[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0).astype(np.float32)
    return rgbe[..., :3].astype(np.float32) * scale[..., None]


def _float_to_rgbe(img: np.ndarray) -> np.ndarray:
    """(…, 3) float -> (…, 4) uint8 RGBE (negative and non-finite values are written as 0)."""
    img = np.nan_to_num(np.asarray(img, dtype=np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    img = np.maximum(img, 0.0)
    v = img.max(axis=-1)
    m, e = np.frexp(v)
    out = np.zeros(img.shape[:-1] + (4,), np.uint8)
    ok = v >= 1e-32
    scale = np.where(ok, m * 256.0 / np.where(ok, v, 1.0), 0.0)
    rgb = np.clip(np.floor(img * scale[..., None]), 0, 255)
    out[..., :3] = rgb.astype(np.uint8)
    out[..., 3] = np.where(ok, np.clip(e + 128, 0, 255), 0).astype(np.uint8)
    return out


def read_hdr(path) -> np.ndarray:
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return _parse_hdr(data, path)


def _parse_hdr(data: bytes, path: Path) -> np.ndarray:
    if not (data.startswith(b"#?RADIANCE") or data.startswith(b"#?RGBE")):
        raise ToolError(f"{path}: not a Radiance .hdr file (missing '#?RADIANCE' signature)")
    pos = 0
    fmt = None
    # header: lines up to an empty line
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise ToolError(f"{path}: truncated .hdr header (no blank line before the resolution)")
        line = data[pos:end].rstrip(b"\r")
        pos = end + 1
        if line == b"":
            break
        if line.startswith(b"FORMAT="):
            fmt = line[7:].strip().decode("latin-1")
    if fmt is not None and fmt != "32-bit_rle_rgbe":
        raise ToolError(f"{path}: unsupported .hdr pixel format {fmt!r} (only 32-bit_rle_rgbe)")
    end = data.find(b"\n", pos)
    if end < 0:
        raise ToolError(f"{path}: truncated .hdr (no resolution line)")
    res = data[pos:end].decode("latin-1").split()
    pos = end + 1
    if len(res) != 4 or res[0] not in ("-Y", "+Y") or res[2] not in ("+X", "-X"):
        raise ToolError(f"{path}: unsupported .hdr resolution line {' '.join(res)!r} "
                        "(expected '-Y H +X W')")
    try:
        h, w = int(res[1]), int(res[3])
    except ValueError:
        raise ToolError(f"{path}: bad .hdr resolution line {' '.join(res)!r}") from None
    if h <= 0 or w <= 0 or h * w > 1 << 28:
        raise ToolError(f"{path}: bad .hdr image size {w}x{h}")
    bb = data[pos:]                      # bytes: fast scalar indexing
    buf = np.frombuffer(bb, np.uint8)    # numpy view: fast slice copies
    rgbe = np.empty((h, w, 4), np.uint8)
    p = 0
    nb = len(buf)
    for y in range(h):
        if p + 4 <= nb and 8 <= w < 32768 and bb[p] == 2 and bb[p + 1] == 2 and bb[p + 2] < 128:
            # new-style RLE scanline
            sw = (bb[p + 2] << 8) | bb[p + 3]
            if sw != w:
                raise ToolError(f"{path}: corrupt RLE scanline {y} (width {sw} != {w})")
            p += 4
            for c in range(4):
                row = rgbe[y, :, c]
                x = 0
                while x < w:
                    if p >= nb:
                        raise ToolError(f"{path}: truncated RLE data at scanline {y}")
                    cnt = bb[p]
                    p += 1
                    if cnt > 128:
                        cnt -= 128
                        if x + cnt > w or p >= nb:
                            raise ToolError(f"{path}: corrupt RLE run at scanline {y}")
                        row[x:x + cnt] = bb[p]
                        p += 1
                    else:
                        if cnt == 0 or x + cnt > w or p + cnt > nb:
                            raise ToolError(f"{path}: corrupt RLE data at scanline {y}")
                        row[x:x + cnt] = buf[p:p + cnt]
                        p += cnt
                    x += cnt
        else:
            # flat or old-style RLE (1,1,1,n repeats the previous pixel n << shift times)
            x = 0
            shift = 0
            while x < w:
                if p + 4 > nb:
                    raise ToolError(f"{path}: truncated pixel data at scanline {y}")
                px = buf[p:p + 4]
                p += 4
                if px[0] == 1 and px[1] == 1 and px[2] == 1:
                    cnt = int(px[3]) << shift
                    if x == 0 or x + cnt > w:
                        raise ToolError(f"{path}: corrupt old-style RLE at scanline {y}")
                    rgbe[y, x:x + cnt] = rgbe[y, x - 1]
                    x += cnt
                    shift += 8
                else:
                    rgbe[y, x] = px
                    x += 1
                    shift = 0
    img = _rgbe_to_float(rgbe)
    if res[0] == "+Y":
        img = img[::-1]
    if res[2] == "-X":
        img = img[:, ::-1]
    return np.ascontiguousarray(img)


def write_hdr(path, img: np.ndarray) -> None:
    """Write a flat (uncompressed) 32-bit_rle_rgbe file: valid for every Radiance reader."""
    img = _as_rgb(img, path)
    h, w = img.shape[:2]
    header = (b"#?RADIANCE\n# written by pytools\nFORMAT=32-bit_rle_rgbe\n\n"
              + f"-Y {h} +X {w}\n".encode())
    try:
        with open(path, "wb") as f:
            f.write(header)
            f.write(_float_to_rgbe(img).tobytes())
    except OSError as exc:
        raise ToolError(f"{path}: cannot write: {exc.strerror or exc}") from None


# --------------------------------------------------------------------------------------------
# OpenEXR
# --------------------------------------------------------------------------------------------

def _openexr():
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover
        raise ToolError("the OpenEXR package is not installed (pip install OpenEXR)") from None
    return OpenEXR


def read_exr(path, with_header: bool = False, extra_channels: bool = False):
    """Read an EXR as (H, W, 3) float32 (R, G, B; a Y-only file is replicated).

    with_header: also return the header dict. extra_channels: also return a dict of the other
    single channels (e.g. 'mask')."""
    OpenEXR = _openexr()
    path = Path(path)
    if not path.is_file():
        raise ToolError(f"{path}: no such file")
    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            header = dict(f.header())
            chans = {k: np.asarray(v.pixels) for k, v in f.channels().items()}
    except ToolError:
        raise
    except Exception as exc:  # OpenEXR raises RuntimeError / ValueError with long texts
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ToolError(f"{path}: cannot read as OpenEXR: {msg}") from None
    names = list(chans)

    def pick(c):
        if c in chans:
            return c
        for n in names:  # layered: "xxx.R"
            if n.rsplit(".", 1)[-1] == c:
                return n
        return None

    r, g, b = pick("R"), pick("G"), pick("B")
    if r and g and b:
        img = np.stack([chans[r], chans[g], chans[b]], axis=-1)
        used = {r, g, b}
    elif pick("Y"):
        y = pick("Y")
        img = np.repeat(chans[y][..., None], 3, axis=-1)
        used = {y}
    else:
        raise ToolError(f"{path}: no R,G,B (or Y) channels in EXR (has {', '.join(names)})")
    if img.ndim != 3:
        raise ToolError(f"{path}: unsupported EXR channel layout (subsampled channels?)")
    img = np.ascontiguousarray(img.astype(np.float32))
    out = [img]
    if with_header:
        out.append(header)
    if extra_channels:
        out.append({k: v.astype(np.float32) for k, v in chans.items()
                    if k not in used and v.ndim == 2 and v.shape == img.shape[:2]})
    return out[0] if len(out) == 1 else tuple(out)


def write_exr(path, img: np.ndarray, extra: dict | None = None, attrs: dict | None = None,
              half: bool = False) -> None:
    """Write float RGB channels R, G, B (float32, or half with half=True), ZIP compressed,
    scanline. extra: additional single channels {name: (H, W) array}. attrs: string attributes."""
    OpenEXR = _openexr()
    img = _as_rgb(img, path)
    dt = np.float16 if half else np.float32
    chans = {c: np.ascontiguousarray(img[..., i].astype(dt)) for i, c in enumerate("RGB")}
    for k, v in (extra or {}).items():
        chans[k] = np.ascontiguousarray(np.asarray(v, dtype=dt))
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for k, v in (attrs or {}).items():
        header[k] = str(v)
    try:
        with OpenEXR.File(header, chans) as f:
            f.write(str(path))
    except Exception as exc:
        raise ToolError(f"{path}: cannot write EXR: {str(exc).splitlines()[0] if str(exc) else exc}") from None


# --------------------------------------------------------------------------------------------
# generic
# --------------------------------------------------------------------------------------------

def _as_rgb(img, path) -> np.ndarray:
    img = np.asarray(img, dtype=np.float32)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=-1)
    if img.ndim != 3 or img.shape[2] not in (3, 4):
        raise ToolError(f"{path}: image to write must be (H, W, 3), got {img.shape}")
    return img[..., :3]


def require_file(path) -> Path:
    """`path` as a Path, or a one-line ToolError when it is missing or a directory."""
    path = Path(path)
    if not path.exists():
        raise ToolError(f"{path}: no such file")
    if path.is_dir():
        raise ToolError(f"{path}: is a directory, expected an image file")
    return path


def read_image(path, with_header: bool = False):
    """Read .hdr/.pic or .exr by extension (falls back to the file's magic bytes)."""
    path = require_file(path)
    try:
        with open(path, "rb") as f:
            magic = f.read(10)
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if magic[:4] == b"\x76\x2f\x31\x01":
        return read_exr(path, with_header=with_header)
    if magic.startswith(b"#?"):
        img = read_hdr(path)
        return (img, {}) if with_header else img
    ext = path.suffix.lower()
    if ext == ".exr":
        raise ToolError(f"{path}: not an OpenEXR file (bad magic number)")
    if ext in (".hdr", ".pic", ".rgbe"):
        raise ToolError(f"{path}: not a Radiance .hdr file (missing '#?RADIANCE' signature)")
    raise ToolError(f"{path}: unsupported image format {ext or '(no extension)'} "
                    "(expected .hdr or .exr)")


def write_image(path, img: np.ndarray, **kw) -> None:
    ext = os.path.splitext(str(path))[1].lower()
    if ext == ".exr":
        write_exr(path, img, **kw)
    elif ext in (".hdr", ".pic", ".rgbe"):
        write_hdr(path, img)
    else:
        raise ToolError(f"{path}: unsupported output format {ext or '(no extension)'} "
                        "(expected .hdr or .exr)")
