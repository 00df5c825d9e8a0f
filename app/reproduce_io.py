"""What `footlab reproduce` writes for either robot: JSON-safe values, DIR/results.json and the PNG figures.

The claims tables and the figures themselves are per paper (`app.reproduce` for LOLA, `app.hume_reproduce`
for Hume); this module only holds the file-writing both share.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

FIGURE_DPI = 110


def jsonable(o):
    """`o` with numpy arrays, scalars and bools made plain, dict keys made str, and non-finite floats None."""
    if isinstance(o, dict):
        return {str(k): jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return jsonable(o.tolist())
    if isinstance(o, (np.bool_, bool)):
        return bool(o)
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, (float, np.floating)):
        return float(o) if math.isfinite(o) else None
    return o


def write_results(path: Path, robot: str, quick: bool, rows: list[dict], runs: dict[str, dict],
                  extra: dict | None = None) -> Path:
    """DIR/results.json: robot, quick, creation time, `extra` keys, the table rows and every run without its series."""
    raw = {"robot": robot, "quick": quick, "created": time.strftime("%Y-%m-%dT%H:%M:%S"), **(extra or {}),
           "rows": rows, "runs": {k: {kk: vv for kk, vv in r.items() if kk != "series"} for k, r in runs.items()}}
    path.write_text(json.dumps(jsonable(raw), indent=1))
    return path


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(plt, fig, path: Path) -> Path:
    """Lay out, write as PNG at FIGURE_DPI and close `fig`; returns `path`."""
    fig.tight_layout()
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)
    return path
