"""optimize: robust gear sizing with optax.

space = design_space(aircraft)                       # the gear's DESIGN_PARAMETERS:
                                                     # groups, bounds, free/fixed
problem = Problem(aircraft, space, cases, reference_lb, stroke_ft, sink_ref, settings,
                  ObjectiveSpec(), ConstraintSpec())
result = run(problem, LoopSpec())                    # L-BFGS (or optax) on the augmented
                                                     # Lagrangian, stopped on its KKT residual
"""

from ._config import DESIGN_SCHEMA as DESIGN_SCHEMA
from ._config import OPTIMIZE_SCHEMA as OPTIMIZE_SCHEMA
from ._config import design_from_config as design_from_config
from ._constraints import ConstraintSpec as ConstraintSpec
from ._design import DEFAULT_BOUNDS as DEFAULT_BOUNDS
from ._design import GEAR_MODELS as GEAR_MODELS
from ._design import Design as Design
from ._design import DesignSpace as DesignSpace
from ._design import default_groups as default_groups
from ._design import design_space as design_space
from ._design import split_parameter as split_parameter
from ._evaluate import linear_drop_optimum as linear_drop_optimum
from ._first_order import step as step
from ._loop import Result as Result
from ._loop import init_state as init_state
from ._loop import run as run
from ._objective import ObjectiveSpec as ObjectiveSpec
from ._objective import static_load_lb as static_load_lb
from ._problem import Problem as Problem
from ._problem import evaluate as evaluate
from ._problem import evaluate_terms as evaluate_terms
from ._spec import LoopSpec as LoopSpec
from .cli import run_optimize as run_optimize
