"""Image I/O: Radiance .hdr (RGBE, flat and RLE) and OpenEXR (via the official `OpenEXR` package).

Every image is a float32 numpy array of shape (H, W, 3), row 0 at the top, linear radiance.
Every failure raises :class:`ToolError` with a one-line message that names the file.
"""
from __future__ import annotations

import os
import stat
import sys
import tempfile
from pathlib import Path

import numpy as np

from .errors import ToolError  # noqa: F401  (re-exported: callers catch io.ToolError)
from .schema import limit  # noqa: F401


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
    data = read_input(path)
    return _parse_hdr(data, Path(path))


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


class _DecoderMessages:
    """What the OpenEXR library prints on the process's stdout and stderr meanwhile: it reports
    a corrupt chunk there (and returns what it decoded, or raises a vaguer error), not in its
    exception. `text` holds it once the block has ended, however it ended."""

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self.tmp = tempfile.TemporaryFile()
        self.saved = [os.dup(1), os.dup(2)]
        for fd in (1, 2):
            os.dup2(self.tmp.fileno(), fd)
        self.text = ""
        return self

    def __exit__(self, *exc):
        for fd, saved in zip((1, 2), self.saved):
            os.dup2(saved, fd)
            os.close(saved)
        self.tmp.seek(0)
        self.text = self.tmp.read().decode("utf-8", "replace")
        self.tmp.close()
        return False

    def first(self, path) -> str:
        """The first line it printed, without the file name it starts with."""
        lines = [ln.strip() for ln in self.text.splitlines() if ln.strip()]
        if not lines:
            return ""
        line = lines[0]
        return line[len(str(path)) + 1:].strip() if line.startswith(f"{path}:") else line


def read_exr(path, with_header: bool = False, extra_channels: bool = False):
    """Read an EXR as (H, W, 3) float32 (R, G, B; a Y-only file is replicated).

    with_header: also return the header dict. extra_channels: also return a dict of the other
    single channels (e.g. 'mask')."""
    OpenEXR = _openexr()
    path = require_file(path)

    said = _DecoderMessages()

    def fail(msg):
        msg = said.first(path) or msg   # the library's own line is the precise one
        msg = msg.strip().splitlines()[0] if msg.strip() else "unreadable"
        return ToolError(f"{path}: cannot read as OpenEXR: {msg}")
    try:
        # the header first: the pixel count is checked before the library allocates it
        with said, OpenEXR.File(str(path), header_only=True) as f:
            lo, hi = f.header()["dataWindow"]
        w, h = int(hi[0]) - int(lo[0]) + 1, int(hi[1]) - int(lo[1]) + 1
        side, most = limit("image_dimension"), limit("image_pixels")
        if not (0 < w <= side and 0 < h <= side) or w * h > most:
            raise ToolError(f"{path}: EXR data window {w}x{h} is outside 1..={side} per side "
                            f"and {most} pixels")
        with said, OpenEXR.File(str(path), separate_channels=True) as f:
            header = dict(f.header())
            chans = {k: np.asarray(v.pixels) for k, v in f.channels().items()}
        # a corrupt chunk: the library prints a warning and returns what it could decode
        if said.first(path):
            raise fail("")
    except ToolError:
        raise
    except Exception as exc:  # OpenEXR raises RuntimeError / ValueError with long texts
        raise fail(str(exc) or type(exc).__name__) from None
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
        shown = ", ".join(n.encode("unicode_escape").decode("ascii") for n in names)   # one line
        raise ToolError(f"{path}: no R,G,B (or Y) channels in EXR (has {shown})")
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


def require_file(path, what: str = "an image file", cap: str = "file_bytes") -> Path:
    """`path` as a Path, or a one-line ToolError when it cannot be read as an input file: an
    empty path, missing, a directory, not a regular file (a pipe, socket or device: /dev/zero
    would be read forever) or over the renderer's size limit for one input file."""
    if isinstance(path, str) and not path:
        raise ToolError("empty path")
    if "\0" in str(path):
        raise ToolError(f"{str(path)!r}: a path with a NUL byte")
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        raise ToolError(f"{path}: no such file") from None
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(st.st_mode):
        raise ToolError(f"{path}: is a directory, expected {what}")
    if not stat.S_ISREG(st.st_mode):
        raise ToolError(f"{path}: is not a regular file (a pipe, socket or device)")
    cap = limit(cap)
    if st.st_size > cap:
        raise ToolError(f"{path}: is {st.st_size} bytes, over the limit of {cap} for one input file")
    return path


def read_input(path, what: str = "an image file", cap: str = "file_bytes") -> bytes:
    """The bytes of the input file `path`, checked by `require_file` (`cap`: the limit's name,
    "text_bytes" for scene files and sh.json)."""
    path = require_file(path, what, cap)
    try:
        # checked again on the opened file (a path swapped for a pipe after the check is not
        # waited on: O_NONBLOCK), and never more than the size it reports: /proc files say 0
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise ToolError(f"{path}: is not a regular file (a pipe, socket or device)")
            data = f.read(st.st_size + 1)
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(data) > st.st_size:
        raise ToolError(f"{path}: holds more than the {st.st_size} bytes its size says (a /proc "
                        "or other synthetic file is not an input)")
    return data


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


def check_output(path, suffixes=None, what: str = "output") -> None:
    """Fail before the work, not after it, on an output path that cannot be written: an
    unsupported suffix (when `suffixes` are given), a folder or special file in its place, a
    parent that is missing or not a folder, or a special folder (/dev, /proc, /sys) — the
    renderer refuses the same."""
    if "\0" in str(path):
        raise ToolError(f"{str(path)!r}: a path with a NUL byte")
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise ToolError(f"{path}: unsupported {what} format {p.suffix or '(none)'} "
                        f"(expected {' or '.join(suffixes)})")
    parent = p.resolve().parent
    if any(parent == Path(d) or Path(d) in parent.parents for d in ("/dev", "/proc", "/sys")):
        raise ToolError(f"{path}: the {what} would go into {parent}, a special folder")
    if p.exists() and not p.is_file():
        raise ToolError(f"{path}: the {what} path is a folder or special file")
    if parent.exists() and not parent.is_dir():
        raise ToolError(f"{path}: {parent} is not a folder")


def check_hdr_out(path) -> None:
    """Fail before the work, not after it, on an output name we cannot write."""
    if Path(path).suffix.lower() not in (".exr", ".hdr", ".pic", ".rgbe"):
        raise ToolError(f"{path}: unsupported output format {Path(path).suffix or '(none)'} "
                        "(expected .exr or .hdr)")
    check_output(path)
