"""Black-box policy search over Gaussian search distributions (all solvers maximize returns)."""

from ps_solvers.admd import ADMD, ADMDParams, ADMDState
from ps_solvers.cmaes import CMAES, CMAESParams, CMAESState
from ps_solvers.diagnostics import Diagnostics
from ps_solvers.distributions import Gaussian, GaussianMixture, kl_divergence, weighted_fit
from ps_solvers.dmd import DMD, DMDParams, DMDState
from ps_solvers.pgpe import PGPE, PGPEParams, PGPEState
from ps_solvers.registry import SOLVERS, hyperparameter_types, make_solver, parse_assignments
from ps_solvers.reps import REPS, REPSParams, REPSState
from ps_solvers.runner import EpochRecord, Result, optimize, optimize_many
from ps_solvers.validation import check_told

__all__ = [
    "ADMD",
    "ADMDParams",
    "ADMDState",
    "CMAES",
    "CMAESParams",
    "CMAESState",
    "DMD",
    "DMDParams",
    "DMDState",
    "Diagnostics",
    "EpochRecord",
    "Gaussian",
    "GaussianMixture",
    "PGPE",
    "PGPEParams",
    "PGPEState",
    "REPS",
    "REPSParams",
    "REPSState",
    "Result",
    "SOLVERS",
    "check_told",
    "hyperparameter_types",
    "kl_divergence",
    "make_solver",
    "optimize",
    "optimize_many",
    "parse_assignments",
    "weighted_fit",
]
