"""landing_jax: differentiable, vectorised landing-gear dynamics on still and moving decks.

Every public name is loaded on first use (`_PUBLIC` says from which module): importing the
package imports nothing else, so that the command line can start a process before JAX is
imported (`io/figure_process.py`), and a second `landing-jax simulate` reads its stored program
back without the solver's libraries (diffrax, ~0.3 s; `io/saved_programs.py`).
"""

from typing import TYPE_CHECKING

__version__ = "0.1.0"

_PUBLIC = {
    "GRAVITY_FT_S2": "._aircraft",
    "TRICYCLE": "._aircraft",
    "Aircraft": "._aircraft",
    "kolar2003": "._aircraft",
    "single_gear": "._aircraft",
    "tricycle_layout": "._aircraft",
    "Deck": "._deck",
    "Landing": "._dynamics",
    "StrutEnergy": "._energy",
    "strut_energy": "._energy",
    "AbstractGear": "._gear",
    "LinearGear": "._gear",
    "ModalSolution": "._modal",
    "bisect_root": "._modal",
    "modal_landing": "._modal",
    "phase_eigenvalues": "._modal",
    "ATMOSPHERE_PSI": "._oleo",
    "OleoGear": "._oleo",
    "kolar2003_oleo": "._oleo",
    "Loads": "._results",
    "Trajectory": "._results",
    "SolverSettings": "._settings",
    "case_mesh": "._sharding",
    "initialize_multihost": "._sharding",
    "split_cases": "._sharding",
    "strong_floats": "._solve_inputs",
    "SEA_STATES": "._spectral",
    "ShipRAO": "._spectral",
    "sea_state_deck": "._spectral",
    "spectral_deck": "._spectral",
    "FailedCasesError": "._status",
    "Status": "._status",
    "require_ok": "._status",
    "Touchdown": "._touchdown",
    "AbstractTyre": "._tyre",
    "LinearTyre": "._tyre",
    "TableTyre": "._tyre",
    "ConfigError": ".io.schema",
    "ConfigWarning": ".io.schema",
    "CaseBatch": "._batch",
    "batch_loads": "._batch",
    "map_chunks": "._batch",
    "pad_cases": "._batch",
    "generate_cases": "._cases",
    "pad_components": "._cases",
    "sea_state_cases": "._cases",
    "Sensitivities": "._sensitivity",
    "batch_sensitivities": "._sensitivity",
    "landing_loads": "._simulate",
    "simulate": "._simulate",
    "CASES_SCHEMA": ".io.cases_config",
    "cases_from_config": ".io.cases_config",
}
"""Each public name and the module it is defined in (`io.schema`, `io.cases_config`: the
edge's config errors and the [cases] section)."""


def __getattr__(name: str):
    if name in _PUBLIC:
        import importlib

        value = getattr(importlib.import_module(_PUBLIC[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))


__all__ = sorted(_PUBLIC)

if TYPE_CHECKING:
    from ._aircraft import GRAVITY_FT_S2 as GRAVITY_FT_S2
    from ._aircraft import TRICYCLE as TRICYCLE
    from ._aircraft import Aircraft as Aircraft
    from ._aircraft import kolar2003 as kolar2003
    from ._aircraft import single_gear as single_gear
    from ._aircraft import tricycle_layout as tricycle_layout
    from ._batch import CaseBatch as CaseBatch
    from ._batch import batch_loads as batch_loads
    from ._batch import map_chunks as map_chunks
    from ._batch import pad_cases as pad_cases
    from ._cases import generate_cases as generate_cases
    from ._cases import pad_components as pad_components
    from ._cases import sea_state_cases as sea_state_cases
    from ._deck import Deck as Deck
    from ._dynamics import Landing as Landing
    from ._energy import StrutEnergy as StrutEnergy
    from ._energy import strut_energy as strut_energy
    from ._gear import AbstractGear as AbstractGear
    from ._gear import LinearGear as LinearGear
    from ._modal import ModalSolution as ModalSolution
    from ._modal import bisect_root as bisect_root
    from ._modal import modal_landing as modal_landing
    from ._modal import phase_eigenvalues as phase_eigenvalues
    from ._oleo import ATMOSPHERE_PSI as ATMOSPHERE_PSI
    from ._oleo import OleoGear as OleoGear
    from ._oleo import kolar2003_oleo as kolar2003_oleo
    from ._results import Loads as Loads
    from ._results import Trajectory as Trajectory
    from ._sensitivity import Sensitivities as Sensitivities
    from ._sensitivity import batch_sensitivities as batch_sensitivities
    from ._settings import SolverSettings as SolverSettings
    from ._sharding import case_mesh as case_mesh
    from ._sharding import initialize_multihost as initialize_multihost
    from ._sharding import split_cases as split_cases
    from ._simulate import landing_loads as landing_loads
    from ._simulate import simulate as simulate
    from ._solve_inputs import strong_floats as strong_floats
    from ._spectral import SEA_STATES as SEA_STATES
    from ._spectral import ShipRAO as ShipRAO
    from ._spectral import sea_state_deck as sea_state_deck
    from ._spectral import spectral_deck as spectral_deck
    from ._status import FailedCasesError as FailedCasesError
    from ._status import Status as Status
    from ._status import require_ok as require_ok
    from ._touchdown import Touchdown as Touchdown
    from ._tyre import AbstractTyre as AbstractTyre
    from ._tyre import LinearTyre as LinearTyre
    from ._tyre import TableTyre as TableTyre
    from .io.cases_config import CASES_SCHEMA as CASES_SCHEMA
    from .io.cases_config import cases_from_config as cases_from_config
    from .io.schema import ConfigError as ConfigError
    from .io.schema import ConfigWarning as ConfigWarning
