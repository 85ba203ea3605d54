"""One CPU device per core (`landing_jax.io.devices`) and batches split over them by XLA's
SPMD partitioner (`batch_loads(..., mesh=mesh)` without chunks, `_sharding.split_cases`): the
same loads and gradients as one device, to the solver's tolerance."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from landing_jax.io import devices


def test_device_count_from_the_environment(monkeypatch):
    monkeypatch.delenv(devices.DEVICES_ENV, raising=False)
    assert devices.requested_cpu_devices() == devices.usable_cores() >= 1
    monkeypatch.setenv(devices.DEVICES_ENV, "auto")
    assert devices.requested_cpu_devices() == devices.usable_cores()
    monkeypatch.setenv(devices.DEVICES_ENV, " 3 ")
    assert devices.requested_cpu_devices() == 3
    for bad in ("0", "-2", "two", "1.5"):
        monkeypatch.setenv(devices.DEVICES_ENV, bad)
        with pytest.raises(ValueError, match=f"{devices.DEVICES_ENV}='{bad}'"):
            devices.requested_cpu_devices()


def test_a_started_backend_keeps_its_devices():
    import jax

    jax.numpy.zeros(1).block_until_ready()  # the backend is up in the suite's process
    before = jax.device_count()
    assert devices.configure_cpu_devices(before + 1) is None
    assert jax.device_count() == before


_SPLIT = """
import numpy as np, jax
from landing_jax.io.devices import configure_cpu_devices, case_mesh_for
assert configure_cpu_devices() == 2  # LANDING_JAX_CPU_DEVICES=2, before any JAX operation
jax.config.update("jax_enable_x64", True)
from landing_jax.io.cache import enable_compilation_cache
enable_compilation_cache()  # as conftest.py does for the suite's own processes
import equinox as eqx
import landing_jax as lj
from landing_jax._sensitivity import design_vector, with_design
assert jax.device_count() == 2 and case_mesh_for(3) is None
mesh = case_mesh_for(8)
settings = lj.SolverSettings(duration_s=0.3, rtol=1e-10, atol=1e-12, max_steps=512)
aircraft = lj.strong_floats(lj.kolar2003(3000.0))
cases = lj.sea_state_cases(8, seed=4, sea_state=5)
one = eqx.filter_jit(lambda ac, c: lj.batch_loads(ac, c, settings))
split = eqx.filter_jit(lambda ac, c: lj.batch_loads(ac, c, settings, mesh=mesh))
a, b = one(aircraft, cases), split(aircraft, cases)
assert len(b.peak_force_lb.sharding.device_set) == 2, b.peak_force_lb.sharding  # split, 4 + 4
assert len(a.peak_force_lb.sharding.device_set) == 1
for f in ("peak_force_lb", "smooth_peak_force_lb", "peak_stroke_ft", "first_contact_s"):
    x, y = np.asarray(getattr(a, f)), np.asarray(getattr(b, f))
    assert np.all(np.isfinite(x) == np.isfinite(y)), f
    ok = np.isfinite(x)
    err = np.max(np.abs(x[ok] - y[ok]) / np.maximum(np.abs(x[ok]), 1e-300))
    print(f, err)
    assert err < 2e-8, (f, err)
# the gradient of the worst smooth peak (reverse mode through the checkpointed loop) and its
# forward-mode tangents, split and not
def worst(p, c, s, m):
    loads = lj.batch_loads(with_design(aircraft, p), c, s, mesh=m)
    return jax.scipy.special.logsumexp(loads.smooth_peak_force_lb / 1e3)
p = design_vector(aircraft)
g1 = eqx.filter_jit(jax.grad(worst))(p, cases, settings, None)
g2 = eqx.filter_jit(jax.grad(worst))(p, cases, settings, mesh)
fwd = settings.replace(derivatives="forward")
j2 = eqx.filter_jit(jax.jacfwd(worst))(p, cases, fwd, mesh)
scale = np.max(np.abs(np.asarray(g1)))
for what, g in (("grad", g2), ("jacfwd", j2)):
    err = np.max(np.abs(np.asarray(g) - np.asarray(g1))) / scale
    print(what, err)
    assert err < 5e-6, (what, err)
"""


def test_batches_split_over_two_cpu_devices_equal_one():
    """Not bitwise: each device's 4 cases are compiled as a batch of 4, which rounds differently
    from a batch of 8 in the last bit, and step control turns that into other steps. Measured
    (2026-12-21, rtol 1e-10): peaks 1.3e-9 (force), 1.5e-9 (smooth), 2.5e-9 (stroke) apart
    relative, first contacts 2.6e-12; the split gradient 5.7e-7 of its largest entry from one
    device's, in reverse and forward mode alike (as far apart as forward from reverse mode,
    `test_sensitivity.py -k agree`). Tolerances ~10x."""
    env = dict(os.environ, JAX_PLATFORMS="cpu", **{devices.DEVICES_ENV: "2"})
    env.pop("XLA_FLAGS", None)
    root = Path(__file__).resolve().parent.parent
    env["PYTHONPATH"] = os.pathsep.join([str(root), env.get("PYTHONPATH", "")])
    r = subprocess.run(
        [sys.executable, "-c", _SPLIT], env=env, capture_output=True, text=True, timeout=600
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]


def test_resuming_on_another_device_count_warns(tmp_path):
    """An optimisation checkpoint records the device count; resuming on another one warns
    (the rest of the run then agrees with an uninterrupted one to the solver's tolerance)."""
    import io
    import json

    import jax
    import jax.numpy as jnp
    import numpy as np

    from optimize._checkpoint import load_checkpoint, save_checkpoint

    state = {"u": jnp.arange(3.0)}
    path = tmp_path / "checkpoint.npz"
    save_checkpoint(path, state, [{"step": 0}], "fp")
    with np.load(path) as z:
        meta, arrays = json.loads(str(z["meta"])), {k: z[k] for k in z.files if k != "meta"}
    assert meta["devices"] == jax.device_count()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # same count: no warning
        load_checkpoint(path, state, "fp")
    meta["devices"] = jax.device_count() + 1
    buf = io.BytesIO()
    np.savez(buf, meta=np.asarray(json.dumps(meta)), **arrays)
    path.write_bytes(buf.getvalue())
    with pytest.warns(UserWarning, match=f"written on {jax.device_count() + 1} device"):
        restored, history = load_checkpoint(path, state, "fp")
    np.testing.assert_array_equal(restored["u"], state["u"])
    assert history == [{"step": 0}]


def test_a_bad_device_count_is_a_usage_error(monkeypatch, capsys, tmp_path):
    """The command line names the variable and exits 2, before solving anything."""
    from landing_jax.io import cli

    monkeypatch.setenv(devices.DEVICES_ENV, "many")
    code = cli.main(["simulate", "experiments/simulate_kolar2003.toml", "--out", str(tmp_path)])
    assert code == 2
    assert f"{devices.DEVICES_ENV}='many'" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
