"""`landing-jax simulate`'s landing.png drawn by a second process, started with the command.

A second run of a config (its program stored: `saved_programs`) spends about as long on its
figure as on everything else: importing matplotlib (0.5 s), making the figure's axes and tick
marks (0.3 s) and rendering it (0.4 s), one after the other after the solve. `start` forks a
process when the command starts, before this one imports JAX (a fork after JAX has started
its threads is unsafe), which imports matplotlib, lays the empty figure out (`plots.landing_axes`)
and waits, on the other core, while this one imports JAX, reads the config and solves.
`landing_png` then sends it the landing's histories (NumPy arrays) and gets the PNG's bytes
back: only the drawing and rendering are left after the solve.

The bytes are those `plots.landing_figure` and `files.figure_png` give in this process (the
same code; `tests/test_figure_process.py`). With no such process (not started: Python, the
tests, other commands; no `os.fork`; it failed or ended) `landing_png` draws here. The child
ignores Ctrl-C and ends when this process closes its pipe, or ends itself.
"""

from __future__ import annotations

import os
import pickle
import signal
import traceback
import types
import warnings

TICKS = 12
"""Tick marks made per axis before the data arrive (matplotlib uses as many as it needs)."""

TRAJECTORY_FIELDS = (
    "time_s",
    "q",
    "force_lb",
    "stroke_ft",
    "stroke_rate_ft_s",
    "load_factor",
    "contact_change_s",
    "contact_change_active",
)
"""What `plots.landing_figure` reads of a `Trajectory` (with `gear_names` and
`loads.first_contact_s`)."""

_child: tuple[int, int, int] | None = None  # (pid, write fd, read fd)


def start() -> bool:
    """Fork the figure process (once; call it before JAX is imported). False where there is
    no `os.fork`."""
    global _child
    if _child is not None or not hasattr(os, "fork"):
        return _child is not None
    jobs_r, jobs_w = os.pipe()
    results_r, results_w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns into the caller's code
        code = 1
        try:
            os.close(jobs_w)
            os.close(results_r)
            code = _serve(jobs_r, results_w)
        finally:
            os._exit(code)
    os.close(jobs_r)
    os.close(results_w)
    _child = (pid, jobs_w, results_r)
    return True


def _serve(jobs_fd: int, results_fd: int) -> int:
    """The child: lay the figure out, draw the one landing it is sent, reply, end."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    os.environ["MPLBACKEND"] = "Agg"
    with os.fdopen(jobs_fd, "rb") as jobs, os.fdopen(results_fd, "wb") as results:
        axes, reply = None, None
        try:
            from . import files, plots

            axes = plots.landing_axes(ticks=TICKS)
        except BaseException:
            reply = ("error", traceback.format_exc())  # sent once a landing arrives
        try:
            job = pickle.load(jobs)
        except EOFError:  # the parent is done without a figure, or gone
            return 0
        if axes is not None:
            try:
                traj = _trajectory(job.pop("trajectory"))
                reply = ("png", files.figure_png(plots.landing_figure(traj, axes=axes, **job)))
            except BaseException:
                reply = ("error", traceback.format_exc())
        pickle.dump(reply, results)
    return 0


def _fields(traj) -> dict:
    import numpy as np

    return {
        **{k: np.asarray(getattr(traj, k)) for k in TRAJECTORY_FIELDS},
        "gear_names": tuple(traj.gear_names),
        "first_contact_s": np.asarray(traj.loads.first_contact_s),
    }


def _trajectory(fields: dict):
    loads = types.SimpleNamespace(first_contact_s=fields.pop("first_contact_s"))
    return types.SimpleNamespace(loads=loads, **fields)


def _from_child(job: dict) -> bytes | None:
    """The child's PNG for `job`, or None (with a warning) if it fails; it is reaped."""
    global _child
    pid, jobs_w, results_r = _child
    _child = None
    reply = None
    try:
        with os.fdopen(jobs_w, "wb") as jobs:
            pickle.dump(job, jobs)
        with os.fdopen(results_r, "rb") as results:
            reply = pickle.load(results)
    except (OSError, EOFError, pickle.UnpicklingError):
        pass
    finally:
        _reap(pid)
    if reply is not None and reply[0] == "png":
        return reply[1]
    why = reply[1].strip().splitlines()[-1] if reply else "it ended without a reply"
    warnings.warn(f"landing.png: the figure process failed ({why}); drawn here", stacklevel=3)
    return None


def running() -> bool:
    """Whether a figure process waits for a landing to draw."""
    return _child is not None


def landing_png(traj, title: str = "", deck_ft=None, efficiency=None) -> bytes:
    """landing.png's bytes: `plots.landing_figure(traj, title, deck_ft, efficiency)` rendered
    by the figure process when one was started, else here."""
    if _child is not None:
        job = dict(trajectory=_fields(traj), title=title, deck_ft=deck_ft, efficiency=efficiency)
        png = _from_child(job)
        if png is not None:
            return png
    from . import files, plots

    return files.figure_png(plots.landing_figure(traj, title, deck_ft, efficiency))


def stop() -> None:
    """End the figure process if it still waits (its pipe closed: it ends by itself)."""
    global _child
    if _child is None:
        return
    pid, jobs_w, results_r = _child
    _child = None
    for fd in (jobs_w, results_r):
        os.close(fd)
    _reap(pid)


def _reap(pid: int) -> None:
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:  # already reaped
        pass
