"""Black-box policy search over Gaussian search distributions (all solvers maximize returns).

The names below are imported on first use (PEP 562), so that ``import ps_solvers.cli`` (the
``ps-solve`` entry point) is light until it has set up its Ctrl-C handling; ``from ps_solvers
import optimize`` and ``ps_solvers.optimize`` work as before, and so does any submodule
(``ps_solvers.policies``).
"""

import importlib as _importlib
import typing as _typing

if _typing.TYPE_CHECKING:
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

_EXPORTS = {
    "ADMD": "ps_solvers.admd",
    "ADMDParams": "ps_solvers.admd",
    "ADMDState": "ps_solvers.admd",
    "CMAES": "ps_solvers.cmaes",
    "CMAESParams": "ps_solvers.cmaes",
    "CMAESState": "ps_solvers.cmaes",
    "Diagnostics": "ps_solvers.diagnostics",
    "Gaussian": "ps_solvers.distributions",
    "GaussianMixture": "ps_solvers.distributions",
    "kl_divergence": "ps_solvers.distributions",
    "weighted_fit": "ps_solvers.distributions",
    "DMD": "ps_solvers.dmd",
    "DMDParams": "ps_solvers.dmd",
    "DMDState": "ps_solvers.dmd",
    "PGPE": "ps_solvers.pgpe",
    "PGPEParams": "ps_solvers.pgpe",
    "PGPEState": "ps_solvers.pgpe",
    "SOLVERS": "ps_solvers.registry",
    "hyperparameter_types": "ps_solvers.registry",
    "make_solver": "ps_solvers.registry",
    "parse_assignments": "ps_solvers.registry",
    "REPS": "ps_solvers.reps",
    "REPSParams": "ps_solvers.reps",
    "REPSState": "ps_solvers.reps",
    "EpochRecord": "ps_solvers.runner",
    "Result": "ps_solvers.runner",
    "optimize": "ps_solvers.runner",
    "optimize_many": "ps_solvers.runner",
    "check_told": "ps_solvers.validation",
}
"""Each public name and the module it is defined in."""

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


def __getattr__(name: str) -> _typing.Any:
    """A public name (imported now from its module), or a submodule."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(_importlib.import_module(module), name)
    elif not name.startswith("__"):
        try:
            value = _importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
