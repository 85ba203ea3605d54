"""The command line's start and end: `simulate` and `--version` parse without importing the
other commands' modules, as the full parser parses them; the executable's fast exit
(`exit_now`) keeps the exit code, flushed output and `atexit` handlers, and exits as usual
while a non-daemon thread runs; a still deck is evaluated on the host as the zeros it is."""

import subprocess
import sys

import numpy as np
import pytest
from helpers import approx

import landing_jax as lj
from landing_jax.io import outputs
from landing_jax.io.cli import LIGHT_FIRST_ARGS, build_parser


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "c.toml", "--out", "o"],
        ["simulate", "c.toml", "--out", "o", "--force", "--quiet"],
        ["simulate", "c.toml", "--no-progress", "--out", "o"],
    ],
)
def test_light_parser_parses_simulate_as_the_full_one(argv):
    assert argv[0] in LIGHT_FIRST_ARGS
    light, full = build_parser(full=False).parse_args(argv), build_parser().parse_args(argv)
    assert vars(light) == vars(full)
    assert light.func is full.func


def test_light_parser_has_only_simulate_and_the_full_one_every_command():
    choices = lambda p: set(p._subparsers._group_actions[0].choices)  # noqa: E731
    assert choices(build_parser(full=False)) == {"simulate"}
    assert choices(build_parser()) == {"simulate", "sweep", "sensitivity", "optimize", "run"}


@pytest.mark.parametrize("command", ["simulate", "sweep", "sensitivity", "optimize", "run"])
def test_main_parses_every_command(command, capsys, monkeypatch):
    """`main` builds the light parser for `simulate` only; every other command still parses
    (its --help names it), and a simulate parses with the other commands left unimported."""
    from landing_jax.io import cli

    built = []
    build = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda full=True: (built.append(full), build(full))[1])
    with pytest.raises(SystemExit) as e:
        cli.main([command, "--help"])
    assert e.value.code == 0
    assert capsys.readouterr().out.startswith(f"usage: landing-jax {command} ")
    assert built == [command != "simulate"]


EXIT_SCRIPT = """
import atexit, sys, threading, time
from landing_jax.io.cli import exit_now
atexit.register(lambda: print("atexit ran", flush=True))
print("out", end="")  # no newline and no flush: exit_now flushes
sys.stderr.write("err")
if sys.argv[1] == "thread":
    threading.Thread(target=lambda: (time.sleep(0.5), print(" thread done"))).start()
exit_now(int(sys.argv[2]))
raise SystemExit(99)  # never reached
"""


@pytest.mark.parametrize(("mode", "code"), [("plain", 0), ("plain", 3), ("thread", 1)])
def test_exit_now_keeps_code_output_and_atexit(mode, code):
    run = subprocess.run(
        [sys.executable, "-c", EXIT_SCRIPT, mode, str(code)], capture_output=True, text=True
    )
    assert run.returncode == code
    assert run.stderr == "err"
    expected = "out" + (" thread done\n" if mode == "thread" else "") + "atexit ran\n"
    assert run.stdout == expected


def test_still_deck_is_zeros_without_evaluating_it():
    aircraft = lj.kolar2003()
    t = np.linspace(0.0, 0.5, 7)
    still = lj.Deck.still()
    assert outputs.still_deck(still)
    assert outputs.deck_displacement_ft(still, aircraft, t).tolist() == [[0.0] * 3] * 7
    assert outputs.deck_velocity_at_spot_ft_s(still) == 0.0
    moving = lj.Deck.sinusoidal(heave_amplitude_ft=2.0, heave_period_s=8.0)
    assert not outputs.still_deck(moving)
    d = outputs.deck_displacement_ft(moving, aircraft, t)
    # heave only: every gear sees the deck's heave 2 sin(2 pi t / 8) (ft, down +), to rounding
    heave = 2.0 * np.sin(2 * np.pi * t / 8.0)
    assert np.max(np.abs(d - heave[:, None])) < 1e-12
    assert outputs.deck_velocity_at_spot_ft_s(moving) == approx(2.0 * 2 * np.pi / 8.0, rel=1e-14)


def test_save_figure_draws_once_and_writes_what_savefig_writes(tmp_path, monkeypatch):
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.figure
    import matplotlib.pyplot as plt

    from landing_jax.io import files

    def figure():
        fig, ax = plt.subplots(1, 2, figsize=(5, 3))
        ax[0].plot([0, 1, 2], [0, 1, 4], label="x²")
        ax[0].legend(loc="best")
        ax[1].set_title("a title")
        ax[1].set_ylabel("a label (1000 lbf)")
        fig.tight_layout()
        return fig

    buf = io.BytesIO()
    plain = figure()
    plain.savefig(buf, format="png", dpi=110, metadata={"Software": None})
    plt.close(plain)
    draws = []
    draw = matplotlib.figure.Figure.draw
    monkeypatch.setattr(
        matplotlib.figure.Figure, "draw", lambda self, r: (draws.append(1), draw(self, r))[1]
    )
    path = files.save_figure(figure(), tmp_path / "f.png")
    assert len(draws) == 1  # savefig alone draws twice (a layout pass, then the rendering)
    assert path.read_bytes() == buf.getvalue()
