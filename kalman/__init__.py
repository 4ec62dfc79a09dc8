"""kalman: symbolic re-derivation and checking of control results for swimmers in flow.

The general toolkit: systems and flows, symbolic analysis (Faxén laws,
linearisation, Kalman tests, brackets, small-time local controllability,
the maximum principle, Jeffery orbits), numerics (generated code,
simulation, noise, minimum time) and claims.  A paper is a client package (see :class:`Paper`); the first one
ships as :mod:`kalman.checks`.  Everything else is in the subpackages
:mod:`kalman.systems`, :mod:`kalman.analysis`, :mod:`kalman.mintime`,
:mod:`kalman.claims` and :mod:`kalman.export`.  ``kalman.to_casadi`` and
``kalman.to_control`` export a system to CasADi and python-control,
``kalman.to_state_space`` its linearisation to a ``control.StateSpace`` and
``kalman.min_time_opti`` a minimum-time problem to a ``casadi.Opti``, and
``kalman.refine_on_free_grid`` solves it again with the interval lengths free; they
need the optional extras ``casadi`` and ``control`` and are imported on first use.
"""

from kalman.analysis.brackets import accessibility, lie_bracket
from kalman.analysis.controllability import (
    kalman_determinant,
    kalman_matrix,
    kalman_rank,
    partial_kalman_determinant,
    partial_kalman_matrix,
    silverman_meadows,
)
from kalman.analysis.jeffery import jeffery_period, jeffery_solution
from kalman.analysis.linearise import Linearisation, linearise, reference_trajectory
from kalman.analysis.pontryagin import (
    Hamiltonian,
    command_law,
    costate_equations,
    hamiltonian,
    poisson_bracket,
    singular_control,
)
from kalman.analysis.stlc import stlc
from kalman.claims.paper import Paper
from kalman.claims.registry import Claim, Outcome, Verdict, check, load_registry
from kalman.codegen.modules import numpy_function
from kalman.errors import (
    InfeasibleError,
    InputError,
    KalmanError,
    ModelError,
    ParameterError,
    SolverError,
    UncertifiedError,
)
from kalman.export.derive import derive_system
from kalman.latex.notation import Notation
from kalman.latex.parser import parse_printed
from kalman.latex.printer import to_latex
from kalman.mintime.certificates.certificate import Certificate, certify
from kalman.mintime.problem import MinTimeProblem
from kalman.mintime.search import solve_min_time
from kalman.mintime.solution import MinTimeSolution, SearchOptions
from kalman.simulation.controls import PiecewiseConstant
from kalman.simulation.simulate import simulate
from kalman.simulation.trajectory import Trajectory
from kalman.stochastic.ensembles import euler_maruyama
from kalman.stochastic.small_noise import small_noise_covariance
from kalman.stochastic.spread import spread
from kalman.systems.canonical import canonical
from kalman.systems.faxen import (
    Flow,
    extensional_flow,
    faxen_velocities,
    poiseuille_flow,
    rotational_flow,
    shape_parameter,
    shear_flow,
    swimmer_system,
)
from kalman.systems.model_file import load_model_file
from kalman.systems.models import swimmer_in_flow, swimmer_in_shear
from kalman.systems.system import ControlSystem

#: the spelling of SymPy mechanics and python-control
linearize = linearise

#: exports that need an optional extra, imported on first use (not in ``__all__``, so
#: ``import kalman`` and ``from kalman import *`` never need CasADi or python-control)
_OPTIONAL = {
    "min_time_opti": ("kalman.export.interop.opti", "casadi"),
    "refine_on_free_grid": ("kalman.export.interop.free_grid", "casadi"),
    "to_casadi": ("kalman.export.interop.casadi", "casadi"),
    "to_control": ("kalman.export.interop.control", "control"),
    "to_state_space": ("kalman.export.interop.control", "control"),
}


def __dir__() -> list[str]:
    return sorted([*globals(), *_OPTIONAL])


def __getattr__(name: str) -> object:
    """``kalman.to_casadi``, ``to_control``, ``to_state_space``, ``min_time_opti`` and
    ``refine_on_free_grid``, on first use."""
    if name not in _OPTIONAL:
        raise AttributeError(f"module 'kalman' has no attribute {name!r}")
    import importlib

    module, extra = _OPTIONAL[name]
    try:
        return getattr(importlib.import_module(module), name)
    except ImportError as exc:
        raise ImportError(
            f"kalman.{name} needs the optional extra: pip install 'kalman[{extra}]'"
        ) from exc


__all__ = [
    "Certificate",
    "Claim",
    "ControlSystem",
    "Flow",
    "Hamiltonian",
    "InfeasibleError",
    "InputError",
    "KalmanError",
    "Linearisation",
    "MinTimeProblem",
    "MinTimeSolution",
    "ModelError",
    "Notation",
    "Outcome",
    "Paper",
    "ParameterError",
    "PiecewiseConstant",
    "SearchOptions",
    "SolverError",
    "Trajectory",
    "UncertifiedError",
    "Verdict",
    "accessibility",
    "canonical",
    "certify",
    "check",
    "command_law",
    "costate_equations",
    "derive_system",
    "euler_maruyama",
    "extensional_flow",
    "faxen_velocities",
    "hamiltonian",
    "jeffery_period",
    "jeffery_solution",
    "kalman_determinant",
    "kalman_matrix",
    "kalman_rank",
    "lie_bracket",
    "linearise",
    "linearize",
    "load_model_file",
    "load_registry",
    "numpy_function",
    "parse_printed",
    "partial_kalman_determinant",
    "partial_kalman_matrix",
    "poiseuille_flow",
    "poisson_bracket",
    "reference_trajectory",
    "rotational_flow",
    "shape_parameter",
    "shear_flow",
    "silverman_meadows",
    "simulate",
    "singular_control",
    "small_noise_covariance",
    "solve_min_time",
    "spread",
    "stlc",
    "swimmer_in_flow",
    "swimmer_in_shear",
    "swimmer_system",
    "to_latex",
]
