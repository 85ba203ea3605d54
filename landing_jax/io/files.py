"""Writing results: atomic files, JSON without NaN/inf, CSV tables. Used by the CLI and runner."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np


def jsonable(x):
    """Plain-JSON version of x: arrays to lists, non-finite floats to None (JSON null), -0.0
    to 0.0."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if hasattr(x, "shape"):
        arr = np.asarray(x)
        if arr.ndim == 0:
            return jsonable(arr.item())
        return [jsonable(v) for v in arr.tolist()]
    if isinstance(x, float):
        return (x + 0.0) if math.isfinite(x) else None  # x + 0.0: -0.0 -> 0.0
    if isinstance(x, np.generic):
        return jsonable(x.item())
    return x


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()

WRITE_HOOKS: list = []
"""Called with each path before `write_atomic` writes it (a claimed run folder records the
files its run writes: `_runs.RunFolder.record`)."""


def write_atomic(path: str | Path, text: str | bytes) -> Path:
    """Write via a temp file in the same folder and rename, so readers never see half a file."""
    path = Path(path)
    for hook in tuple(WRITE_HOOKS):
        hook(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(text, bytes) else "w"
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file the usual mode
        with os.fdopen(fd, mode) as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def write_json(path, obj) -> Path:
    return write_atomic(path, json.dumps(jsonable(obj), indent=2, sort_keys=False) + "\n")


def write_csv(path, columns: dict[str, np.ndarray]) -> Path:
    """Columns of equal length; floats written with repr (round-trip exact, deterministic),
    NaN and inf as empty cells (null), -0.0 as 0.0."""
    names = list(columns)
    data = [np.asarray(columns[n]) for n in names]
    n = len(data[0]) if data else 0
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for i in range(n):
        w.writerow([_cell(col[i]) for col in data])
    return write_atomic(path, buf.getvalue())


def _cell(v):
    v = v.item() if hasattr(v, "item") else v
    if isinstance(v, float):
        return repr(v + 0.0) if math.isfinite(v) else ""
    return v


def figure_png(fig) -> bytes:
    """A matplotlib figure as PNG bytes (110 dpi, no timestamps in the metadata); the figure
    is closed.

    A figure whose layout is done (`fig.tight_layout()` leaves a placeholder layout engine) is
    rendered without one: with any engine `savefig` first lays every text out in a draw that
    renders nothing, then again in the draw that renders (a new renderer, so nothing is reused:
    0.1-0.3 s of landing.png's ~1 s). The PNG is the same, byte for byte."""
    from matplotlib.layout_engine import PlaceHolderLayoutEngine

    if isinstance(fig.get_layout_engine(), PlaceHolderLayoutEngine):
        fig.set_layout_engine(None)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def save_figure(fig, path) -> Path:
    """Save a matplotlib figure atomically as PNG (`figure_png`)."""
    return write_atomic(path, figure_png(fig))
