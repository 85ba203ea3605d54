"""`[deck] model = "spectral"`: its config keys (`SPECTRAL_DECK_SCHEMA`) and the ship and deck
a validated `[deck]` table gives; the sea model itself is `landing_jax._spectral`."""

from __future__ import annotations

import jax

from .._deck import Deck
from .._spectral import (
    DEFAULT_COMPONENTS,
    KNOT_FT_S,
    MAX_COMPONENTS,
    MAX_HS_FT,
    SEA_STATES,
    ShipRAO,
    spectral_deck,
)
from .schema import ConfigError, Key, bounded, non_negative, number, period, positive, seed, where


def _spectral_schema():
    d = ShipRAO()
    return {
        "sea_state": Key(int, None, lambda v: v in SEA_STATES, "a sea state 3, 4, 5 or 6"),
        "hs_ft": bounded(
            None,
            0.0,
            MAX_HS_FT,
            " (ft, significant wave height)",
            lo_open=True,
            why="the highest significant wave heights measured at sea are ~19 m "
            "(62 ft); sea state 9 begins at 14 m",
        ),
        "modal_period_s": period(None, " (s, modal period of the wave spectrum)"),
        "n_components": Key(
            int,
            DEFAULT_COMPONENTS,
            lambda v: 1 <= v <= MAX_COMPONENTS,
            f"an integer in [1, {MAX_COMPONENTS}]",
            why=f"{MAX_COMPONENTS} bins split the band [0.5, 4] w_p finer than "
            "1e-3 w_p; more only cost every solver step (3 sines each)",
        ),
        "phase_seed": seed(None, " (default: the top-level seed)"),
        "heading_deg": number(d.heading_deg, expected="a wave heading in deg (180 = head seas)"),
        "ship_speed_kn": non_negative(10.0, " (knots)"),
        "ship_length_ft": positive(d.length_ft, " (ft)"),
        "ship_beam_ft": positive(d.beam_ft, " (ft)"),
        "ship_draft_ft": non_negative(d.draft_ft, " (ft)"),
        "heave_natural_period_s": period(d.heave_period_s),
        "pitch_natural_period_s": period(d.pitch_period_s),
        "roll_natural_period_s": period(d.roll_period_s),
        "heave_damping_ratio": positive(d.heave_damping),
        "pitch_damping_ratio": positive(d.pitch_damping),
        "roll_damping_ratio": positive(d.roll_damping),
    }


SPECTRAL_DECK_SCHEMA = _spectral_schema()
"""`[deck]` keys of model = "spectral" (besides touchdown_aft_ft, touchdown_starboard_ft,
time_offset_s). A single landing uses sea_state's mid-range H_s and most probable T_p unless
hs_ft / modal_period_s are given; the phases come from phase_seed (default: the seed)."""


def ship_from_config(d: dict) -> ShipRAO:
    """A ShipRAO from a validated [deck] table."""
    f = float
    return ShipRAO(
        length_ft=f(d["ship_length_ft"]),
        beam_ft=f(d["ship_beam_ft"]),
        draft_ft=f(d["ship_draft_ft"]),
        heave_period_s=f(d["heave_natural_period_s"]),
        pitch_period_s=f(d["pitch_natural_period_s"]),
        roll_period_s=f(d["roll_natural_period_s"]),
        heave_damping=f(d["heave_damping_ratio"]),
        pitch_damping=f(d["pitch_damping_ratio"]),
        roll_damping=f(d["roll_damping_ratio"]),
        heading_deg=f(d["heading_deg"]),
        speed_ft_s=f(d["ship_speed_kn"]) * KNOT_FT_S,
    )


def deck_from_config(d: dict, seed: int, source: str) -> Deck:
    """One spectral Deck from a validated [deck] table (model = "spectral")."""
    hs, tp = d["hs_ft"], d["modal_period_s"]
    if d["sea_state"] is not None:
        preset = SEA_STATES[d["sea_state"]]
        hs = preset.hs_ft if hs is None else hs
        tp = preset.modal_period_s if tp is None else tp
    for key, v in (("hs_ft", hs), ("modal_period_s", tp)):
        if v is None:
            raise ConfigError(
                f"{where(source, 'deck', key)}: missing; a spectral deck needs "
                "hs_ft and modal_period_s, or a sea_state"
            )
    phase_seed = seed if d["phase_seed"] is None else d["phase_seed"]
    return spectral_deck(
        jax.random.key(phase_seed),
        hs,
        tp,
        ship_from_config(d),
        d["n_components"],
        d["touchdown_aft_ft"],
        d["touchdown_starboard_ft"],
        d["time_offset_s"],
    )
