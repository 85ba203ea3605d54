"""landing.png drawn by the process `landing-jax simulate` forks at its start
(`io/figure_process.py`): the same bytes as drawn in-process; a figure process that dies is
replaced by drawing here, with a warning; one left waiting ends when told. Each runs in a
fresh interpreter (forking the test worker, whose JAX runs threads, would be unsafe), on a
landing made of NumPy arrays (no JAX in it)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = """
import os, signal, sys, time, types, warnings
from landing_jax.io import figure_process
assert figure_process.start() and figure_process.running()
import numpy as np
t = np.linspace(0.0, 0.5, 51)
w = np.clip(np.sin(2 * np.pi * t / 0.4), 0.0, None)
force = np.stack([1e5 * w, 8e4 * w, 2e4 * np.roll(w, 5)], axis=1)
traj = types.SimpleNamespace(
    time_s=t, q=np.stack([t, 0.01 * t, -0.02 * t], axis=1), force_lb=force,
    stroke_ft=force / 3e5, stroke_rate_ft_s=np.gradient(force / 3e5, t, axis=0),
    load_factor=force.sum(1) / 13700.0, gear_names=("left_main", "right_main", "nose"),
    contact_change_s=np.zeros(0), contact_change_active=np.zeros((0, 3), bool),
    loads=types.SimpleNamespace(first_contact_s=np.array([0.0, 0.0, 0.0125])),
)
args = (traj, "a title", np.zeros((51, 3)), [0.5, 0.51, float("nan")])
mode = sys.argv[1]
if mode == "killed":
    os.kill(figure_process._child[0], signal.SIGKILL)
if mode == "stop":
    pid = figure_process._child[0]
    figure_process.stop()
    assert not figure_process.running()
    try:
        os.kill(pid, 0)
        print("still there")
    except ProcessLookupError:
        print("ended")
    sys.exit(0)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    png = figure_process.landing_png(*args)
assert not figure_process.running()
import matplotlib
matplotlib.use("Agg")
here = figure_process.landing_png(*args)  # no child left: drawn in this process
print("same" if png == here and png[:4] == b"\\x89PNG" else "differ", len(caught))
for w in caught:
    print(w.message)
"""


def run(mode: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.splitlines()


def test_the_figure_process_draws_the_bytes_drawn_here():
    assert run("draw") == ["same 0"]


def test_a_killed_figure_process_is_replaced_by_drawing_here_with_a_warning():
    out = run("killed")
    assert out[0] == "same 1"
    assert "the figure process failed" in out[1] and "drawn here" in out[1]


def test_a_waiting_figure_process_ends_when_stopped():
    assert run("stop") == ["ended"]
