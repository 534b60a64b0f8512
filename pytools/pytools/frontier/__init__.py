"""Speed against accuracy: a measured frontier (docs/frontier.md).

For each scene of a suite (assets/frontier/suite.toml) and each point of a grid of method
settings, `frontier` measures the frame time (`ibl bench`) and the error against the scene's
Mitsuba 3 reference (`ibl render`: frame.exr against the reference, frame.png against the
reference through the CPU twin of the post chain), marks each scene's Pareto front and
writes OUT/frontier.json and OUT/frontier.png. Formats: docs/pytools.md, "frontier".

The parts, by concern (this package re-exports their public names, so `from pytools import
frontier as fr; fr.apply_sets(...)` reads as one module):

- `suite`: the suite file, its grid of points, and what a run selects from it;
- `scenes`: scene dicts: where a point's keys go, absolute paths, the reference scene, TOML;
- `measure`: the error record of a point, the reference's own noise, the Pareto front;
- `runner`: running the suite (render, bench, compare, frontier.json) and the `frontier`
  subcommand;
- `chart`: frontier.png, frontier_edges.png and the markdown table.

The models that `[render] quality = "auto"` fits to a frontier are pytools.quality_fit."""
from .chart import plot, table
from .measure import edge_mask, flip_map, pareto, point_errors, reference_noise
from .runner import (DEFAULT_FRAMES, DEFAULT_SPP, FLIP_NOTE, MASKS, METRIC, QUICK_FRAMES,
                     QUICK_SPP, TIME_NOTE, add_arguments, auto_summary, cmd_frontier,
                     run)
from .scenes import (absolute_paths, apply_sets, object_kinds, reference_data, scene_files,
                     toml_text)
from .suite import (DEFAULT_BUDGETS, RELATIVE, ROLES, TARGET_HELP, TARGETS, Point, Suite,
                    SuiteScene, check_set_key, load_suite, select)

__all__ = [
    "DEFAULT_BUDGETS", "DEFAULT_FRAMES", "DEFAULT_SPP", "FLIP_NOTE", "MASKS", "METRIC",
    "QUICK_FRAMES", "QUICK_SPP", "RELATIVE", "ROLES", "TARGETS", "TARGET_HELP", "TIME_NOTE",
    "Point", "Suite", "SuiteScene", "absolute_paths", "add_arguments", "apply_sets",
    "auto_summary", "check_set_key", "cmd_frontier", "edge_mask", "flip_map", "load_suite",
    "object_kinds", "pareto", "plot", "point_errors", "reference_data", "reference_noise", "run",
    "scene_files", "select", "table", "toml_text",
]
