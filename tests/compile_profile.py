"""Opt-in profile of where the suite's time goes: JAX tracing, lowering and XLA compilation.

`LANDING_JAX_COMPILE_PROFILE=FILE python -m pytest -q` appends one JSON line per test to
FILE.<worker> with the seconds the test spent in each of JAX's compile stages (union of the
stages' time spans, so nested traces are not counted twice), the number of programs it compiled,
and its wall time. `python tests/compile_profile.py FILE` sums them (docs/development.md).
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections import defaultdict

STAGES = {
    "/jax/core/compile/jaxpr_trace_duration": "trace_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
    "/jax/core/compile/backend_compile_duration": "compile_s",
}


def _union_s(spans):
    total, end = 0.0, float("-inf")
    for a, b in sorted(spans):
        if b > end:
            total += b - max(a, end)
            end = b
    return total


class _KeyHandler:
    """Collects (program name, cache key, hit) from the compiler's persistent-cache messages."""

    level = 0

    def __init__(self, sink):
        self.sink = sink

    def handle(self, record):
        text = record.getMessage()
        for marker, hit in (("CACHE MISS for '", False), ("cache hit for '", True)):
            if marker in text:
                name = text.split(marker)[1].split("'")[0]
                key = text.split("key '")[1].split("'")[0] if "key '" in text else ""
                self.sink.append((name, key[-16:], hit))


class CompileProfile:
    """A pytest plugin: register with `config.pluginmanager.register(CompileProfile(path))`."""

    def __init__(self, path):
        worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
        self.path = f"{path}.{worker}"
        self.spans = defaultdict(list)
        self.programs = []
        self.compiles = []  # (program name, XLA compile s) of each compile of >= 0.5 s
        from jax._src import monitoring

        monitoring.register_event_time_span_listener(self._record)
        # the compiler logs each persistent-cache lookup with the program's name and key
        import logging

        log = logging.getLogger("jax._src.compiler")
        log.setLevel(logging.DEBUG)
        log.addHandler(_KeyHandler(self.programs))

    def _record(self, event, start, end, **kwargs):
        if event in STAGES:
            self.spans[STAGES[event]].append((start, end))
            if STAGES[event] == "compile_s" and end - start >= 0.5:
                self.compiles.append((str(kwargs.get("fun_name", "?")), round(end - start, 2)))

    def pytest_runtest_logstart(self, nodeid, location):
        self.spans.clear()
        self.programs.clear()
        self.compiles.clear()
        self.start = time.time()

    def pytest_runtest_logfinish(self, nodeid, location):
        row = {"test": nodeid, "wall_s": round(time.time() - self.start, 3)}
        for stage in STAGES.values():
            row[stage] = round(_union_s(self.spans[stage]), 3)
        row["programs"] = len(self.spans["compile_s"])
        row["keys"] = list(self.programs)
        row["compiles"] = list(self.compiles)
        with open(self.path, "a") as f:
            f.write(json.dumps(row) + "\n")


def summary(prefix, top=40):
    import glob

    files = [p for p in glob.glob(prefix + ".*") if not p.endswith(".main")] or [prefix + ".main"]
    rows = [json.loads(line) for p in files for line in open(p)]
    keys = ["wall_s", "trace_s", "lower_s", "compile_s", "programs"]
    totals = {k: sum(r[k] for r in rows) for k in keys}
    print(f"{len(rows)} tests; " + ", ".join(f"{k} {v:.0f}" for k, v in totals.items()))
    by_file = defaultdict(lambda: defaultdict(float))
    for r in rows:
        for k in keys:
            by_file[r["test"].split("::")[0]][k] += r[k]
    print(f"{'file':42s}" + "".join(f"{k:>10s}" for k in keys))
    for f, v in sorted(by_file.items(), key=lambda kv: -kv[1]["wall_s"]):
        print(f"{f:42s}" + "".join(f"{v[k]:10.0f}" for k in keys))
    print()
    for r in sorted(rows, key=lambda r: -r["wall_s"])[:top]:
        print(f"{r['test'][:90]:90s}" + "".join(f"{r[k]:8.1f}" for k in keys))
    by_name = defaultdict(list)
    for r in rows:
        for name, seconds in r.get("compiles", []):
            by_name[name].append(seconds)
    if by_name:
        print(f"\n{'program (compiles of >= 0.5 s)':42s}{'count':>8s}{'sum_s':>10s}{'max_s':>10s}")
        for name, s in sorted(by_name.items(), key=lambda kv: -sum(kv[1]))[:top]:
            print(f"{name[:42]:42s}{len(s):8d}{sum(s):10.1f}{max(s):10.1f}")


if __name__ == "__main__":
    summary(sys.argv[1])
