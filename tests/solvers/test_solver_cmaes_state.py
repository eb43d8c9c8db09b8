"""CMA-ES states are frozen like every solver's: an old state can be asked and told again.

pycma's object is mutable; each state keeps its own (copies on ask and tell), so the results of a
state do not depend on what was done with it, or with its successors, before.
"""

import warnings

import numpy as np
import pytest

from ps_solvers import make_solver

DIM, N = 4, 8
SCALES = np.array([1.0, 10.0, 100.0, 1000.0])


def returns(x):
    """An ill-conditioned shifted sphere (maximized), so that pycma's C moves away from I."""
    return -np.sum((x - 1.0) ** 2 * SCALES, axis=1)


def advanced(solver, steps, seed=0):
    """The state after ``steps`` ask/tell iterations from ``default_rng(seed)``."""
    state, rng = solver.init(DIM), np.random.default_rng(seed)
    for _ in range(steps):
        x = solver.ask(state, rng, N)
        state = solver.tell(state, x, returns(x))
    return state


def test_telling_a_state_twice_gives_equal_new_states():
    solver = make_solver("CMA-ES")
    state = advanced(solver, 3)
    rng = np.random.default_rng(1)
    x = solver.ask(state, rng, N)
    a = solver.tell(state, x, returns(x))
    solver.ask(a, rng, N)  # the Generator of the ask moves on
    b = solver.tell(state, x, returns(x))  # pycma alone: "tell should only be called once"
    c = solver.tell(state, x, returns(x))
    assert a.iteration == b.iteration == c.iteration == 4
    np.testing.assert_array_equal(solver.mean(c), solver.mean(a))
    assert solver.diagnostics(a) == solver.diagnostics(b)
    np.testing.assert_array_equal(solver.mean(a), solver.mean(b))
    np.testing.assert_array_equal(
        solver.ask(a, np.random.default_rng(2), N), solver.ask(b, np.random.default_rng(2), N)
    )


def test_an_old_state_asks_and_samples_as_before_its_tell():
    solver = make_solver("CMA-ES")
    state = advanced(solver, 3)
    mean = solver.mean(state)
    sampled = solver.sample(state, np.random.default_rng(5), 6)
    x = solver.ask(state, np.random.default_rng(1), N)
    new = solver.tell(state, x, returns(x))
    assert not np.array_equal(solver.mean(new), mean)  # the tell moved the new state's mean
    np.testing.assert_array_equal(solver.ask(state, np.random.default_rng(1), N), x)
    np.testing.assert_array_equal(solver.mean(state), mean)
    np.testing.assert_array_equal(solver.sample(state, np.random.default_rng(5), 6), sampled)


def test_a_branch_from_an_old_state_equals_the_straight_run():
    """Telling an old state other returns gives the state that a run telling them directly gets."""
    solver = make_solver("CMA-ES")
    rng = np.random.default_rng(0)
    state = solver.init(DIM)
    x = solver.ask(state, rng, N)
    kept = solver.tell(state, x, returns(x))
    for _ in range(3):  # go on from kept (with one shared pycma object, state would change too)
        y = solver.ask(kept, rng, N)
        kept = solver.tell(kept, y, returns(y))
    branch = solver.tell(state, x, -returns(x))
    straight = make_solver("CMA-ES")
    first = straight.init(DIM)
    x2 = straight.ask(first, np.random.default_rng(0), N)
    reference = straight.tell(first, x2, -returns(x2))
    np.testing.assert_array_equal(x2, x)
    np.testing.assert_array_equal(solver.mean(branch), straight.mean(reference))
    assert solver.diagnostics(branch) == straight.diagnostics(reference)


def test_the_initial_state_samples_its_start_distribution_before_and_after_asks():
    solver = make_solver("CMA-ES")
    state = solver.init(DIM)
    before = solver.sample(state, np.random.default_rng(3), 5)
    x = solver.ask(state, np.random.default_rng(0), N)
    solver.tell(state, x, returns(x))
    np.testing.assert_array_equal(solver.sample(state, np.random.default_rng(3), 5), before)
    np.testing.assert_array_equal(solver.mean(state), np.zeros(DIM))
    # N(0, init_cov I): the draws of the same Generator, scaled by sqrt(init_cov)
    z = np.random.default_rng(3).standard_normal((5, DIM))
    np.testing.assert_allclose(before, np.sqrt(solver.params.init_cov) * z, rtol=1e-12)


def test_tell_needs_the_samples_of_an_ask_on_the_same_state():
    solver = make_solver("CMA-ES")
    state = advanced(solver, 2)
    x = solver.ask(state, np.random.default_rng(1), N)
    with pytest.raises(ValueError, match="samples of an ask on the same state, unchanged"):
        solver.tell(state, x + 1e-3, returns(x))
    new = solver.tell(state, x, returns(x))
    with pytest.raises(ValueError, match="samples of an ask on the same state, unchanged"):
        solver.tell(new, x, returns(x))  # asked on the old state, not on this one


def test_evaluation_samples_leave_pycmas_mirrored_samples_to_the_next_ask():
    """pycma mirrors samples for populations below 6 (its ``CMA_mirrors``) through the next ask.

    An evaluation ``sample`` on the state's own object took them (pycma warned of orphaned
    injected solutions); on a copy it leaves the run as without samples.
    """
    solver = make_solver("CMA-ES")

    def run(interleave):
        state, rng, other = solver.init(DIM), np.random.default_rng(0), np.random.default_rng(1)
        for _ in range(6):
            x = solver.ask(state, rng, 5)
            state = solver.tell(state, x, returns(x))
            if interleave:
                solver.sample(state, other, 10)
        return solver.mean(state)

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an InjectionWarning would fail the test
        np.testing.assert_array_equal(run(True), run(False))
