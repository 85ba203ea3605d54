"""landing_jax: differentiable, vectorised landing-gear dynamics on still and moving decks."""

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
from ._sensitivity import Sensitivities as Sensitivities
from ._sensitivity import batch_sensitivities as batch_sensitivities
from ._settings import SolverSettings as SolverSettings
from ._sharding import case_mesh as case_mesh
from ._sharding import initialize_multihost as initialize_multihost
from ._sharding import split_cases as split_cases
from ._simulate import Loads as Loads
from ._simulate import Trajectory as Trajectory
from ._simulate import landing_loads as landing_loads
from ._simulate import simulate as simulate
from ._simulate import strong_floats as strong_floats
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

# the edge (`landing_jax.io`, which imports the core above): config errors and the [cases] section
from .io.schema import ConfigError as ConfigError
from .io.schema import ConfigWarning as ConfigWarning

__version__ = "0.1.0"
