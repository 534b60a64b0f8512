"""Soak runs (docs/reliability.md, "Soak"): the renderer's memory over a long run, sampled from
outside the process (/proc/PID/status VmRSS), must hold flat once warmed up.

- `frames`: `ibl bench SCENE --read-back` renders N frames of a scene (the dynamic scene: moving
  objects, live captures, the post chain), reading each back as `ibl render` does.
- `app`: `ibl app SCENE --script SCRIPT` under a private Xvfb display for a given time; the script
  (assets/scripts/tour.toml) orbits, zooms, switches settings and probes, plays and pauses, and
  repeats until the driver creates its stop file.

Growth is the largest RSS after the warm-up (the first 10 % of the frames run's samples, the
first 20 % of the app's: its first passes through the tour allocate each MSAA count's targets
and each probe's cubes once, a ramp of about two minutes on lavapipe; and never less than the
start-up ramp, 2 s of the frames run and 20 s of the app's, which is all of a short run)
minus the RSS at the end of the warm-up; the slope is a least-squares line through the samples
after it. soak.json holds every sample (seconds, MiB); soak.png charts them."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from . import cli, ibl_cli
from .io import ToolError

ROOT = Path(__file__).resolve().parents[2]
# the app's warm-up: the tour's first passes (see above)
APP_WARMUP_SHARE = 0.2
# the start-up ramp (the probe's cubes, the first captures, the window's targets): the warm-up
# of a short run is at least this long; measured 0.6 s on lavapipe, and for the app the tour's
# first pass, whose last step up (the probe switch) came at 10.5 s here: twice that, for a
# slower machine (at 10 s, the step fell on either side of the warm-up's end from run to run)
FRAMES_WARMUP_MIN_S = 2.0
APP_WARMUP_MIN_S = 20.0


def rss_mib(pid: int) -> float | None:
    """Resident set size of process `pid` in MiB, None once it has ended."""
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


@dataclass
class Run:
    name: str
    command: list
    seconds: float = 0.0
    returncode: int | None = None
    samples: list = field(default_factory=list)   # [seconds, MiB]
    warmup_share: float = 0.1
    warmup_min_s: float = FRAMES_WARMUP_MIN_S
    warm_mib: float = 0.0
    peak_after_warmup_mib: float = 0.0
    growth_mib: float = 0.0
    slope_mib_per_min: float = 0.0
    stderr_tail: str = ""

    def warmup_samples(self) -> int:
        """How many samples the warm-up holds: `warmup_share` of them, and at least those of its
        first `warmup_min_s` seconds, leaving three after it."""
        k = max(1, int(len(self.samples) * self.warmup_share))
        while k < len(self.samples) and self.samples[k - 1][0] < self.warmup_min_s:
            k += 1
        return max(1, min(k, len(self.samples) - 3))

    def summarise(self):
        if len(self.samples) < 4:
            raise ToolError(f"soak {self.name}: only {len(self.samples)} memory samples "
                            f"(the process ended after {self.seconds:.1f} s): {self.stderr_tail}")
        k = self.warmup_samples()
        warm, after = self.samples[k - 1][1], self.samples[k:]
        self.warm_mib = warm
        self.peak_after_warmup_mib = max(m for _, m in after)
        self.growth_mib = self.peak_after_warmup_mib - warm
        n = len(after)
        mt = sum(t for t, _ in after) / n
        mm = sum(m for _, m in after) / n
        var = sum((t - mt) ** 2 for t, _ in after)
        self.slope_mib_per_min = 60.0 * (sum((t - mt) * (m - mm) for t, m in after) / var
                                         if var > 0 else 0.0)


def _sample(proc: subprocess.Popen, run: Run, every_s: float, until=None, log=None,
            stop=None) -> None:
    """Sample `proc`'s RSS every `every_s` seconds until it exits; at `until` seconds call
    `stop()` once (and keep sampling until it has exited)."""
    t0 = time.perf_counter()
    stopped, next_log = False, 60.0
    while proc.poll() is None:
        t = time.perf_counter() - t0
        m = rss_mib(proc.pid)
        if m is not None:
            run.samples.append([round(t, 2), round(m, 2)])
        if until is not None and t >= until and not stopped:
            stop()
            stopped = True
        if log and t >= next_log:
            log(f"soak {run.name}: {t / 60:.0f} min, RSS {m or 0:.0f} MiB")
            next_log += 60.0
        time.sleep(every_s)
    run.seconds = time.perf_counter() - t0
    run.returncode = proc.returncode


def frames(ibl: Path, scene: Path, n: int, size: int, every_s: float = 0.2, log=None) -> Run:
    """`n` frames of `scene` at `size`² through `ibl bench --read-back`."""
    args = ("bench", scene, "--frames", n, "--width", size, "--height", size, "--timestamps",
            "off", "--read-back")
    run = Run("frames", ibl_cli.argv(ibl, *args))
    with tempfile.TemporaryFile() as err:
        proc = ibl_cli.popen(ibl, *args, stdout=subprocess.DEVNULL, stderr=err, cwd=ROOT)
        _sample(proc, run, every_s, log=log)
        err.seek(0)
        run.stderr_tail = err.read().decode("utf-8", "replace")[-2000:]
    if run.returncode != 0:
        raise ToolError(f"soak frames: ibl bench exited {run.returncode}: "
                        f"{run.stderr_tail.strip().splitlines()[-1:] or ''}")
    run.summarise()
    return run


def _xvfb():
    """A private Xvfb server: (process, DISPLAY)."""
    if shutil.which("Xvfb") is None:
        raise ToolError("Xvfb not found: install Debian's xvfb (scripts/setup.sh does)")
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x800x24",
                             "-nolisten", "tcp"], pass_fds=(w,), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()
    if not number:
        proc.kill()
        raise ToolError("Xvfb did not start")
    return proc, f":{number}"


def app(ibl: Path, scene: Path, script: Path, seconds: float, work: Path, window="960x600",
        every_s: float = 0.5, log=None) -> Run:
    """The desktop app driven by `script` (which repeats until its stop file exists) for
    `seconds`; the stop file is `work`/stop, written into a copy of the script."""
    work.mkdir(parents=True, exist_ok=True)
    stop_file = work / "stop"
    stop_file.unlink(missing_ok=True)
    text = script.read_text().replace("@STOP@", str(stop_file)).replace("@OUT@", str(work))
    if str(stop_file) not in text:
        raise ToolError(f"{script}: the soak script needs repeat_until_file = \"@STOP@\"")
    run_script = work / "script.toml"
    run_script.write_text(text)
    xvfb, display = _xvfb()
    args = ("app", scene, "--script", run_script, "--window", window)
    run = Run("app", ibl_cli.argv(ibl, *args), warmup_share=APP_WARMUP_SHARE,
              warmup_min_s=APP_WARMUP_MIN_S)
    try:
        with tempfile.TemporaryFile() as err:
            env = dict(os.environ, DISPLAY=display)
            proc = ibl_cli.popen(ibl, *args, stdout=subprocess.DEVNULL, stderr=err, cwd=ROOT,
                                 env=env)
            _sample(proc, run, every_s, until=seconds, log=log, stop=stop_file.touch)
            err.seek(0)
            run.stderr_tail = err.read().decode("utf-8", "replace")[-2000:]
    finally:
        xvfb.terminate()
        xvfb.wait(timeout=30)
    if run.returncode != 0:
        raise ToolError(f"soak app: ibl app exited {run.returncode}: "
                        f"{run.stderr_tail.strip().splitlines()[-1:] or ''}")
    run.summarise()
    return run


def chart(runs: list, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(runs), figsize=(6 * len(runs), 3.6), squeeze=False)
    for ax, r in zip(axes[0], runs):
        t = [s[0] / 60 for s in r.samples]
        m = [s[1] for s in r.samples]
        ax.plot(t, m, lw=1)
        k = r.warmup_samples()
        ax.axvline(t[k - 1], color="grey", ls=":", lw=1)
        ax.set_xlabel("minutes")
        ax.set_ylabel("RSS (MiB)")
        ax.set_title(f"{r.name}: growth after warm-up {r.growth_mib:.1f} MiB, "
                     f"{r.slope_mib_per_min:+.2f} MiB/min", fontsize=9)
        ax.set_ylim(0, max(m) * 1.15)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(runs: list, out: Path, meta: dict) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    doc = dict(meta, runs=[asdict(r) for r in runs])
    (out / "soak.json").write_text(json.dumps(doc, indent=1) + "\n")
    chart(runs, out / "soak.png")
    return out / "soak.json"


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_soak(a):
    ibl = ibl_cli.find(a.ibl)
    out = Path(a.out)
    runs = []
    if a.frames > 0:
        cli.log_err(f"soak frames: {a.frames} frames of {a.scene} at {a.size}x{a.size}")
        r = frames(ibl, Path(a.scene), a.frames, a.size, log=cli.log_err)
        cli.log_err(f"soak frames: {r.seconds:.0f} s, warm {r.warm_mib:.1f} MiB, growth after "
                    f"warm-up {r.growth_mib:.1f} MiB, slope {r.slope_mib_per_min:+.3f} MiB/min")
        runs.append(r)
    if a.app_minutes > 0:
        cli.log_err(f"soak app: {a.app_minutes} min of {a.script} under Xvfb")
        r = app(ibl, Path(a.scene), Path(a.script), 60.0 * a.app_minutes, out / "app",
                     log=cli.log_err)
        cli.log_err(f"soak app: {r.seconds:.0f} s, warm {r.warm_mib:.1f} MiB, growth after "
                    f"warm-up {r.growth_mib:.1f} MiB, slope {r.slope_mib_per_min:+.3f} MiB/min")
        runs.append(r)
    if not runs:
        raise ToolError("nothing to run: --frames 0 and --app-minutes 0")
    path = write(runs, out, {"scene": a.scene, "frames": a.frames, "size": a.size,
                             "app_minutes": a.app_minutes, "script": a.script,
                             "ibl": str(ibl.relative_to(ROOT) if ibl.is_relative_to(ROOT)
                                        else ibl)})
    print(f"wrote {path} and {out / 'soak.png'}")
    bad = [r for r in runs if r.growth_mib > a.max_growth_mib]
    for r in bad:
        cli.log_err(f"soak {r.name}: RSS grew {r.growth_mib:.1f} MiB after warm-up, over "
                    f"--max-growth-mib {a.max_growth_mib}")
    return 1 if bad else 0


def add_arguments(sub):
    """The soak subcommand of `python -m pytools`."""
    s = sub.add_parser("soak", help="the renderer's memory over a long run (docs/reliability.md): "
                       "N frames through ibl bench --read-back, then the desktop app under Xvfb "
                       "driven by a repeating script; soak.json and soak.png in --out; exit 1 when "
                       "RSS grows past --max-growth-mib after the warm-up")
    s.add_argument("--scene", default="assets/dynamic.toml")
    s.add_argument("--frames", type=int, default=10000, help="frames of the bench run (0: none)")
    s.add_argument("--size", type=int, default=64, help="frame width and height (64)")
    s.add_argument("--app-minutes", type=float, default=10.0, help="minutes of the app (0: none)")
    s.add_argument("--script", default="assets/scripts/tour.toml")
    s.add_argument("--max-growth-mib", type=float, default=16.0)
    s.add_argument("--out", default="out/soak")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN, else the newer build)")
    s.set_defaults(fn=cmd_soak)
