"""What :func:`ps_solvers.optimize` needs of a solver and of a policy, and how it reads the rest.

The solver contract (docs/extending.md): ``name`` (a string), ``init(dim)`` (which may also
take the keywords of :data:`INIT_BUDGETS`, found by its signature),
``ask(state, rng, n)``, ``tell(state, samples, returns)``, ``sample(state, rng, n)`` and
``mean(state)`` are required; ``params`` and ``diagnostics(state)`` are optional. The policy
contract: ``n_params`` (an int), ``weights(thetas)`` and ``act(weights, obs)`` are required;
``gain(theta)`` (the matrix ``K`` of a linear state feedback ``u = K x``, or None) is optional
and is what the exact LQR gap reads.
"""

from __future__ import annotations

import dataclasses
import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np

from ps_solvers.diagnostics import Diagnostics

__all__ = [
    "INIT_BUDGETS",
    "POLICY_OPTIONAL",
    "POLICY_REQUIRED",
    "SOLVER_OPTIONAL",
    "SOLVER_REQUIRED",
    "check_policy",
    "check_solver",
    "diagnostics_of",
    "gain_of",
    "hyperparameters_of",
    "init_state",
]

SOLVER_REQUIRED = ("name", "init", "ask", "tell", "sample", "mean")
SOLVER_OPTIONAL = ("params", "diagnostics")
POLICY_REQUIRED = ("n_params", "weights", "act")
POLICY_OPTIONAL = ("gain",)

INIT_BUDGETS = ("population", "budget", "iterations_per_epoch")
"""Keywords ``init`` may take (optional, found by its signature): ``population``, the ``n`` of
every ``ask`` (the runner's ``episodes`` per iteration), ``budget``, the run's training
episodes (``epochs * iterations_per_epoch * episodes``), and ``iterations_per_epoch``, the
updates per epoch (ADMD's periodic restart counts epochs of them)."""

_KNOWN = tuple(f.name for f in dataclasses.fields(Diagnostics))


def _missing(obj: Any, names: tuple[str, ...], data: tuple[str, ...]) -> list[str]:
    """The required members ``obj`` lacks: absent, or (methods) not callable."""
    gone = []
    for name in names:
        if not hasattr(obj, name):
            gone.append(name)
        elif name not in data and not callable(getattr(obj, name)):
            gone.append(f"{name} (not callable)")
    return gone


def _refuse(
    obj: Any, kind: str, gone: list[str], required: tuple[str, ...], optional: tuple[str, ...]
) -> None:
    """Raises the one TypeError of a contract check, if anything is ``gone``."""
    if gone:
        raise TypeError(
            f"{type(obj).__name__} object is not a {kind}: it lacks {', '.join(gone)}; "
            f"a {kind} needs {', '.join(required)} (optional: {', '.join(optional)}; "
            "docs/extending.md)"
        )


def check_solver(solver: Any) -> None:
    """Raises one TypeError naming what ``solver`` lacks of the required solver contract.

    Raises:
        TypeError: a required member missing or not callable, or a ``name`` that is not a
            non-empty string.
    """
    gone = _missing(solver, SOLVER_REQUIRED, ("name",))
    if not gone and (not isinstance(solver.name, str) or not solver.name):
        gone = [f"name (a non-empty str, got {solver.name!r})"]
    _refuse(solver, "solver", gone, SOLVER_REQUIRED, SOLVER_OPTIONAL)


def check_policy(policy: Any) -> None:
    """Raises one TypeError naming what ``policy`` lacks of the required policy contract.

    Raises:
        TypeError: a required member missing or not callable, or an ``n_params`` that is not
            a positive int.
    """
    gone = _missing(policy, POLICY_REQUIRED, ("n_params",))
    if not gone:
        n = policy.n_params
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            gone = [f"n_params (a positive int, got {n!r})"]
    _refuse(policy, "policy", gone, POLICY_REQUIRED, POLICY_OPTIONAL)


def _keywords(method: Any) -> set[str]:
    """The names ``method`` takes as keywords (none where its signature cannot be read)."""
    try:
        parameters = inspect.signature(method).parameters.values()
    except (TypeError, ValueError):  # e.g. a builtin without a signature
        return set()
    named = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return {p.name for p in parameters if p.kind in named}


def init_state(
    solver: Any, dim: int, population: int, budget: int, iterations_per_epoch: int
) -> Any:
    """``solver.init(dim)``, with the :data:`INIT_BUDGETS` keywords its signature names.

    Only parameters named so are passed (a ``**kwargs`` is not taken to want them), so an
    ``init(dim)`` of the contract's first form gets ``dim`` alone.
    """
    offered = {
        "population": population,
        "budget": budget,
        "iterations_per_epoch": iterations_per_epoch,
    }
    wanted = _keywords(solver.init)
    return solver.init(dim, **{k: v for k, v in offered.items() if k in wanted})


def hyperparameters_of(solver: Any) -> dict[str, Any]:
    """A solver's ``params`` as the results record them.

    A dataclass's fields, a mapping as it is, else its ``repr`` under the key ``"repr"``; ``{}``
    without ``params`` (or with ``params = None``).
    """
    params = getattr(solver, "params", None)
    if params is None:
        return {}
    if dataclasses.is_dataclass(params) and not isinstance(params, type):
        return dataclasses.asdict(params)
    if isinstance(params, Mapping):
        return dict(params)
    return {"repr": repr(params)}


def _plain(value: Any) -> Any:
    """A diagnostic value as JSON takes it.

    Numbers as Python floats or ints, arrays as lists, anything else not JSON-like as its repr.
    """
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, float, np.integer, np.floating, np.bool_)):
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return repr(value)


def _known(name: str, value: Any) -> float | None:
    """A known diagnostic as a float (or None).

    Raises:
        TypeError: a value that is not a real number or None.
    """
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"diagnostic {name!r} must be a real number or None, got {value!r}")
    return float(value)


def diagnostics_of(solver: Any, state: Any) -> tuple[Diagnostics, dict[str, Any]]:
    """``(diagnostics, extra)`` of a solver's state as the records store them.

    No ``diagnostics`` method, or one returning None: no diagnostics. A :class:`Diagnostics`
    is taken as it is; a mapping or another dataclass gives the known fields (log_std, ess,
    kl_step, ess_z, ess_y) and, in ``extra``, every other key.

    Raises:
        TypeError: ``diagnostics`` returned something else, or a known field that is not a
            number.
    """
    method = getattr(solver, "diagnostics", None)
    found = None if method is None else method(state)
    if found is None:
        return Diagnostics(), {}
    if isinstance(found, Diagnostics):
        return found, {}
    if dataclasses.is_dataclass(found) and not isinstance(found, type):
        found = dataclasses.asdict(found)
    if not isinstance(found, Mapping):
        raise TypeError(
            f"{solver.name}.diagnostics(state) returned {type(found).__name__}; expected a "
            "ps_solvers.Diagnostics, a mapping, a dataclass or None"
        )
    known = {k: _known(k, found[k]) for k in _KNOWN if k in found}
    extra = {str(k): _plain(v) for k, v in found.items() if k not in _KNOWN}
    return Diagnostics(**known), extra


def gain_of(policy: Any, theta: np.ndarray) -> tuple[np.ndarray | None, str | None]:
    """``(K, None)`` for a policy ``u = K x`` at ``theta`` (``policy.gain``), else (None, why)."""
    method = getattr(policy, "gain", None)
    if method is None:
        return None, "the policy has no gain() (linear state feedback u = K x to read off)"
    gain = method(theta)
    if gain is None:
        return None, "the policy is not linear in the state"
    return np.asarray(gain, dtype=np.float64), None
