"""The speed table's profile (`python -m landing_jax.experiments.speed --profile`): kernels of a
profiler trace grouped by kind. Synthetic events: nothing here compiles."""

import pytest

from landing_jax.experiments.speed import kernel_families


def test_kernels_are_grouped_by_kind_and_the_runtime_left_out():
    events = [
        {"ph": "X", "name": "bitcast_concatenate_fusion.4", "dur": 3000.0},
        {"ph": "X", "name": "bitcast_concatenate_fusion.5", "dur": 1000.0},
        {"ph": "X", "name": "bitcast_concatenate_fusion.4", "dur": 500.0},
        {"ph": "X", "name": "copy", "dur": 250.0},
        {"ph": "X", "name": "ThunkExecutor::Execute", "dur": 9e6},
        {"ph": "X", "name": "$api.py:2479 block_until_ready", "dur": 9e6},
        {"ph": "X", "name": "end: copy", "dur": 9e6},
        {"ph": "i", "name": "copy", "dur": 9e6},
    ]
    families = kernel_families(events)
    assert [f[0] for f in families] == ["bitcast_concatenate_fusion", "copy"]
    assert families[0][1] == pytest.approx(4.5)  # ms
    assert families[0][2] == 2  # distinct kernels
    assert families[1][1:] == (pytest.approx(0.25), 1)
