"""The loop's checkpoints: the state's leaves (exact dtypes) and the history (JSON; floats
round-trip exactly) in one .npz, written atomically; a checkpoint of another problem or config
(its fingerprint) is refused. The checkpoint records the process's device count
(`landing_jax.io.devices`): resuming on another count warns, since the cases are then split
otherwise and the rest of the run agrees with an uninterrupted one to the solver's tolerance,
not bit for bit."""

from __future__ import annotations

import io
import json
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from landing_jax.io.files import write_atomic

from ._state import OptState


def save_checkpoint(path, state: OptState, history: list[dict], fingerprint: str) -> None:
    """State leaves (exact dtypes) and history (JSON; floats round-trip exactly), atomically."""
    leaves = jax.tree.leaves(state)
    arrays = {f"leaf_{i:03d}": np.asarray(x) for i, x in enumerate(leaves)}
    meta = {"fingerprint": fingerprint, "history": history, "devices": jax.device_count()}
    meta = json.dumps(meta)
    buf = io.BytesIO()
    np.savez(buf, meta=np.asarray(meta), **arrays)
    write_atomic(path, buf.getvalue())


def load_checkpoint(path, like: OptState, fingerprint: str) -> tuple[OptState, list[dict]]:
    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        if meta["fingerprint"] != fingerprint:
            raise ValueError(
                f"{path}: checkpoint is of another problem or config; delete it or drop --resume"
            )
        devices = meta.get("devices", 1)
        if devices != jax.device_count():
            warnings.warn(
                f"{path}: the checkpoint was written on {devices} device(s) and resumes on "
                f"{jax.device_count()}: the run will agree with an uninterrupted one to the "
                f"solver's tolerance, not bit for bit (LANDING_JAX_CPU_DEVICES={devices} "
                "resumes it bit for bit)",
                stacklevel=2,
            )
        leaves, treedef = jax.tree.flatten(like)
        stored = sum(k.startswith("leaf_") for k in z.files)
        if stored != len(leaves):
            raise ValueError(
                f"{path}: checkpoint has {stored} state leaves, this version's state "
                f"{len(leaves)}: it was written by another version; delete it or drop --resume"
            )
        new = []
        for i, ref in enumerate(leaves):
            a = z[f"leaf_{i:03d}"]
            if a.shape != np.shape(ref) or a.dtype != np.asarray(ref).dtype:
                raise ValueError(f"{path}: checkpoint leaf {i} has shape/dtype {a.shape} {a.dtype}")
            new.append(jnp.asarray(a))
    return jax.tree.unflatten(treedef, new), meta["history"]
