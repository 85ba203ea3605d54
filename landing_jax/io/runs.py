"""Output folders the commands own, Ctrl-C, and run-time solver failures as one-line messages:
the command-line edge shared by `simulate`, `sweep`, `sensitivity`, `optimize` and `run`.

A folder is a command's only if the command wrote the marker `.landing_jax_run` there. The
marker (JSON) holds the run's `status` and the list of `files` it wrote (every `files` write into
the folder is recorded before it happens, so a file a killed run was writing is listed too):

    status        meaning
    running       written at the claim; a folder left so was killed (or is still running)
    finished      the command returned
    interrupted   Ctrl-C
    failed        an exception; `error` says which (e.g. the solver ran out of max_steps)

`claim(out, command, force=, resume=)` applies one rule to every command:

- an `out` that is a file, lies under a file, or cannot be written: `OutPathError`, before
  anything runs;
- a missing or empty folder is claimed (created, marker written);
- a non-empty folder without a marker is refused (`FileExistsError`), even with `force`:
  nothing in it was written by landing-jax;
- a folder with a marker is refused unless `force` (deletes the files the marker lists and
  nothing else: a user's notes or data in the folder survive) or `resume` (keeps them); the
  refusal of an unfinished run says so and offers `--resume` (where it applies) or `--force`.

A run into an empty or missing folder that stops before it wrote a file (a bad config, a solve
that fails) gives the folder back as it was.
`exit_on_interrupt()` makes Ctrl-C end the process at once (exit code 130, the folder marked
interrupted) wherever the main thread is: compiling, in an XLA callback, between chunks.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import json
import os
import re
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

from . import files as _io
from .schema import ConfigError

MARKER = ".landing_jax_run"
"""The file that makes a folder a landing-jax run folder (JSON: status and files written)."""
INTERRUPTED_EXIT = 130
"""Exit code after Ctrl-C (128 + SIGINT), as shells report it."""

_LOCK = threading.RLock()
_ACTIVE: list[RunFolder] = []


class OutPathError(OSError):
    """`--out` cannot be used as an output folder (a file, under a file, or not writable)."""


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def read_marker(path: str | Path) -> dict | None:
    """The marker of run folder `path`, or None where there is none (or it is unreadable)."""
    try:
        state = json.loads((Path(path) / MARKER).read_text())
    except (OSError, ValueError):
        return None
    return state if isinstance(state, dict) and isinstance(state.get("files"), list) else None


def _check_out_path(path: Path) -> list[Path]:
    """Raise `OutPathError` unless `path` can be (or is) a writable folder; return the folders
    that would have to be created, outermost first."""
    if "\0" in str(path):
        raise OutPathError(f"{str(path)!r}: --out: a path cannot hold a null byte")
    try:
        missing = []
        p = Path(os.path.abspath(path))
        while not p.exists():
            if p.is_symlink():
                raise OutPathError(f"{path}: --out: {p} is a broken symbolic link")
            missing.append(p)
            p = p.parent
        if not p.is_dir():
            where = "is a file" if p == Path(os.path.abspath(path)) else f"lies under {p}, a file"
            raise OutPathError(f"{path}: --out {where}; expected a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutPathError(f"{path}: --out: {p} is not writable")
    except OutPathError:
        raise
    except OSError as e:  # e.g. a name too long for the file system
        raise OutPathError(f"{path}: --out: {e.strerror or e}") from None
    return missing[::-1]


def _occupied(path: Path, state: dict, resumable: bool) -> str:
    status = state.get("status")
    resume = "--resume to continue it or " if resumable else ""
    if status == "finished":
        return f"{path}: already holds a run; use --force to replace it" + (
            " or --resume to continue it" if resumable else ""
        )
    how = {
        "running": f"started {state.get('started')} and never finished: killed, or still running",
        "interrupted": "interrupted",
        "failed": f"failed: {state.get('error')}",
    }.get(status, f"status {status!r}")
    return f"{path}: holds an incomplete run ({how}); use {resume}--force to replace it"


@dataclasses.dataclass(eq=False)
class RunFolder:
    """A claimed output folder. `fresh`: it was empty or missing at the claim. `on_end(status,
    error)` (optional) runs when the run ends, under the same lock as the marker update (the
    experiment runner mirrors the status in env.json)."""

    path: Path
    state: dict
    created: list[Path]
    fresh: bool = True
    on_end: Callable[[str, str | None], None] | None = None

    def _write(self) -> None:
        _io.write_json(self.path / MARKER, self.state)

    def record(self, file: str | Path) -> None:
        """List `file` (if inside this folder) among the files the run wrote."""
        try:
            rel = Path(os.path.abspath(file)).relative_to(os.path.abspath(self.path))
        except ValueError:
            return
        name = rel.as_posix()
        if name != MARKER and name not in self.state["files"]:
            with _LOCK:
                self.state["files"].append(name)
                self._write()

    def end(self, status: str, error: str | None = None) -> None:
        """Mark the run ended (`finished`, `interrupted` or `failed`), once. A run that stops
        before it wrote a file into a folder that was empty or missing gives the folder back
        as it was (no marker, none of the folders the claim created)."""
        with _LOCK:
            if self.state["status"] != "running":
                return
            self._release_hook()
            if status != "finished" and self.fresh and not self.state["files"]:
                self.state["status"] = "given back"
                (self.path / MARKER).unlink(missing_ok=True)
                for d in reversed(self.created):
                    with contextlib.suppress(OSError):
                        d.rmdir()
                return
            self.state.update(status=status, ended=_now(), error=error)
            if self.on_end is not None:
                self.on_end(status, error)
            self._write()

    def _release_hook(self) -> None:
        if self in _ACTIVE:
            _ACTIVE.remove(self)
            _io.WRITE_HOOKS.remove(self.record)

    def close(self, exc: BaseException | None = None) -> None:
        """End the run: finished, or interrupted/failed by `exc`."""
        if exc is None:
            self.end("finished")
        elif isinstance(exc, KeyboardInterrupt):
            self.end("interrupted", "interrupted (Ctrl-C)")
        else:
            self.end("failed", describe_error(exc))


def _remove_listed(path: Path, files: list[str]) -> None:
    """Delete the files a run wrote (and temp files of its interrupted writes), then the
    folders that became empty by it; nothing else."""
    root = Path(os.path.abspath(path))
    parents = set()
    for name in files:
        if Path(name).is_absolute() or ".." in Path(name).parts:
            continue  # never outside the folder, whatever the marker says
        f = root / name
        f.unlink(missing_ok=True)
        for tmp in f.parent.glob(f".{f.name}.*.tmp"):
            tmp.unlink(missing_ok=True)
        parents.update(p for p in f.parents if root in p.parents)
    for d in sorted(parents, key=lambda p: -len(p.parts)):
        with contextlib.suppress(OSError):
            d.rmdir()  # only if empty


def claim(
    out: str | Path,
    command: str,
    *,
    force: bool = False,
    resume: bool = False,
    resumable: bool = False,
) -> RunFolder:
    """Claim `out` for `command` (see the module docstring); raises `OutPathError`,
    `FileExistsError` or `ConfigError` (`force` with `resume`) before anything is changed."""
    if force and resume:
        raise ConfigError("--resume and --force exclude each other")
    path = Path(out)
    created = _check_out_path(path)
    files: list[str] = []
    old = None
    if path.is_dir() and any(path.iterdir()):
        old = read_marker(path)
        if old is None:
            raise FileExistsError(
                f"{path}: not empty and not a run folder (no {MARKER} marker: landing-jax did "
                "not create it); refusing to write into it, even with --force; choose another "
                "--out"
            )
        if resume:
            files = list(old["files"])
        elif force:
            _remove_listed(path, old["files"])
        else:
            raise FileExistsError(_occupied(path, old, resumable))
    state = dict(
        landing_jax_run=1,
        command=command,
        status="running",
        started=_now(),
        ended=None,
        error=None,
        files=files,
    )
    folder = RunFolder(path, state, created, fresh=old is None)
    try:
        path.mkdir(parents=True, exist_ok=True)
        folder._write()
    except OSError as e:
        for d in reversed(created):
            with contextlib.suppress(OSError):
                d.rmdir()
        raise OutPathError(f"{path}: --out: cannot write there ({e.strerror or e})") from None
    with _LOCK:
        _ACTIVE.append(folder)
        _io.WRITE_HOOKS.append(folder.record)
    return folder


@contextlib.contextmanager
def run_folder(out, command: str, **kw):
    """`claim(out, command, **kw)` for the block; the block's end (return or exception) marks
    the run finished, interrupted or failed."""
    folder = claim(out, command, **kw)
    try:
        yield folder
    except BaseException as e:
        folder.close(e)
        raise
    folder.close()


# --- run-time failures ------------------------------------------------------------------------

_HINTS = (
    (
        "maximum number of solver steps",
        "the ODE solver used all [solver] max_steps before [solver] duration_s; raise "
        "[solver] max_steps (or shorten duration_s)",
    ),
    (
        "maximum number of steps was reached in the nonlinear solver",
        "a root find inside the solve ran out of steps (exact contact: an event could not be "
        'located); try [solver] contact = "smooth", or report the case',
    ),
    (
        "minimum step size was reached",
        "the ODE solver's step fell below its minimum: the problem is too stiff for [solver] "
        "rtol/atol; check the gear and deck parameters",
    ),
    (
        "more contact changes than solver.max_contact_changes",
        "exact contact: the gears started or stopped pushing more often than [solver] "
        "max_contact_changes allows; raise [solver] max_contact_changes",
    ),
    (
        "a contact change was missed",
        'exact contact missed a contact change; use [solver] contact = "smooth" for this case, '
        "and please report it",
    ),
    (
        "non-finite gear force or stroke",
        "the solve produced NaN or inf gear forces or strokes; check the [gear] and "
        "[touchdown] values",
    ),
    ("non-finite (nan or inf)", "a parameter is NaN or infinite; check the config's numbers"),
    (
        "resource_exhausted",
        "out of memory; lower [cases] chunk_size, [solver] n_output or max_steps",
    ),
)
"""(text in the solver's message, lower case) -> what to change, naming the config key."""


def solver_failure(exc: BaseException) -> bool:
    """Whether `exc` is a run-time failure inside compiled code (equinox `error_if`, diffrax,
    XLA), which `describe_error` turns into a message, rather than a bug."""
    import jax

    names = {t.__name__ for t in type(exc).__mro__}
    return "EquinoxRuntimeError" in names or isinstance(exc, jax.errors.JaxRuntimeError)


def describe_error(exc: BaseException) -> str:
    """One line: what failed and, for known solver failures, the config key to change."""
    text = str(exc).strip()
    said = re.search(r"EquinoxRuntimeError: (.+)", text)  # equinox puts a stack dump first
    first = said.group(1).strip() if said else (text.splitlines() or [type(exc).__name__])[0]
    for needle, hint in _HINTS:
        if needle in first.lower():
            return f"{hint} (solver: {first})"
    return f"{type(exc).__name__}: {first}"


# --- Ctrl-C -----------------------------------------------------------------------------------


def _interrupted() -> None:
    """Mark every claimed folder interrupted, say so, and end the process (no unwinding: a
    thread compiling or running XLA code is never touched)."""
    got = _LOCK.acquire(timeout=5.0)
    try:
        for f in list(_ACTIVE):
            with contextlib.suppress(Exception):
                f.end("interrupted", "interrupted (Ctrl-C)")
    finally:
        if got:
            _LOCK.release()
    with contextlib.suppress(Exception):
        sys.stdout.flush()
    os.write(2, b"\nlanding-jax: interrupted\n")
    os._exit(INTERRUPTED_EXIT)


@contextlib.contextmanager
def exit_on_interrupt():
    """For the block, Ctrl-C (SIGINT) ends the process promptly with exit code 130 and
    "landing-jax: interrupted", the claimed folders marked interrupted.

    The main thread never sees a KeyboardInterrupt (it could land inside XLA compilation or a
    host callback, which swallow or mishandle it): Python's C-level handler writes the signal
    to a pipe (`signal.set_wakeup_fd`) that a watcher thread reads; that thread acts. Outside
    the main thread this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    r, w = os.pipe()
    os.set_blocking(w, False)

    def watch():
        while data := os.read(r, 64):
            if signal.SIGINT in data:
                _interrupted()

    old_fd = signal.set_wakeup_fd(w, warn_on_full_buffer=False)
    old_handler = signal.signal(signal.SIGINT, lambda signum, frame: None)
    watcher = threading.Thread(target=watch, name="landing-jax-sigint", daemon=True)
    watcher.start()
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old_handler)
        signal.set_wakeup_fd(old_fd)
        os.close(w)
        watcher.join()
        os.close(r)
