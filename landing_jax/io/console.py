"""What the command line prints besides its files: stage lines on stderr, the landing table.

Every command takes `--quiet` (no progress bars, no stage lines; results and errors still
print). `--no-progress`, the old spelling of `optimize`, is kept as a hidden alias.
"""

from __future__ import annotations

import argparse
import sys
import time

NO_CONTACT = "no contact"
"""What the landing table prints for a gear that never touches (its stroke and times)."""
DASH = "—"


def help_texts(description: str, epilog: str) -> dict:
    """`add_parser` keywords for a subcommand: its description (wrapped) and an epilog kept as
    written (its lists of outputs and examples)."""
    import textwrap

    return dict(
        description=textwrap.fill(description, 90),
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """`--quiet` (and the hidden deprecated `--no-progress`) on a subcommand: `args.quiet`."""
    parser.add_argument(
        "--quiet", action="store_true", help="no progress bars or stage lines on stderr"
    )
    parser.add_argument("--no-progress", dest="quiet", action="store_true", help=argparse.SUPPRESS)


class Stages:
    """Stage lines on stderr (`landing-jax WHAT [  12.3 s]: MESSAGE`, the time since the
    command started), one as each step starts, so no step of a run is silent for long.
    Silent when `progress` is False."""

    def __init__(self, what: str, progress: bool = True):
        self.what, self.progress = what, progress
        self.t0 = time.perf_counter()

    def __call__(self, message: str) -> None:
        if not self.progress:
            return
        elapsed = time.perf_counter() - self.t0
        print(f"landing-jax {self.what} [{elapsed:6.1f} s]: {message}", file=sys.stderr, flush=True)


def landing_table(metrics: dict) -> str:
    """The console summary of one landing's metrics.json: a row per gear, columns aligned;
    strokes in inches (the files hold ft), a gear that never touches prints "no contact";
    then, with `bottomed` in the metrics, a line saying which gear reached its full stroke."""
    head = (("gear", "<", 12), ("peak force (lbf)", ">", 18), ("max stroke (in)", ">", 17))
    head += (("first contact (s)", ">", 19),)
    row = lambda cells: "".join(f"{c:{a}{w}}" for c, (_, a, w) in zip(cells, head))
    lines = [
        f"contact: {metrics['contact']}   peak load factor: {metrics['peak_load_factor']:.3f}",
        row([h for h, _, _ in head]),
    ]
    for g, f in metrics["peak_force_lb"].items():
        s, t = metrics["max_stroke_ft"][g], metrics["first_contact_s"][g]
        lines.append(
            row(
                [
                    g,
                    format(f, ".1f"),
                    DASH if s is None else format(12 * s, ".3f"),
                    NO_CONTACT if t is None else format(t, ".5f"),
                ]
            )
        )
    bottomed = metrics.get("bottomed")
    if bottomed is not None:
        word = {True: "yes", False: "no", None: "not checked (no stroke_ft)"}
        lines.append("bottomed: " + ", ".join(f"{g} {word[b]}" for g, b in bottomed.items()))
    return "\n".join(lines)
