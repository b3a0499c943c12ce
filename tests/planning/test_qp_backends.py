from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from prunebot.errors import NotFoundError
from prunebot.planning.qp_backends import available_qp_solvers, make_qp_solver


def test_the_three_named_solvers_are_available() -> None:
    assert {"daqp", "osqp", "proxqp"} <= set(available_qp_solvers())
    with pytest.raises(NotFoundError, match="available: .*daqp"):
        make_qp_solver("nope")


@settings(max_examples=40, deadline=None)
@given(
    st.lists(st.floats(0.1, 10.0), min_size=4, max_size=4),
    st.lists(st.floats(-5.0, 5.0), min_size=4, max_size=4),
    st.sampled_from(["daqp", "osqp", "proxqp"]),
)
def test_diagonal_box_qp_solution_is_the_clipped_minimiser(
    diagonal: list[float], linear: list[float], name: str
) -> None:
    # With a diagonal H the box QP separates: x_i = clip(-g_i / h_i, lower_i, upper_i).
    H = np.diag(diagonal)
    g = np.array(linear)
    lower, upper = -np.ones(4), 0.5 * np.ones(4)
    x = make_qp_solver(name).solve(H, g, lower, upper)
    assert x is not None
    np.testing.assert_allclose(x, np.clip(-g / np.array(diagonal), lower, upper), atol=1e-6)
    assert np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12)


def test_coupled_qp_matches_the_unconstrained_solution_when_inside() -> None:
    rng = np.random.default_rng(0)
    A = rng.standard_normal((6, 6))
    H = A.T @ A + np.eye(6)
    g = 0.1 * rng.standard_normal(6)
    expected = np.linalg.solve(H, -g)
    for name in ("daqp", "osqp", "proxqp"):
        x = make_qp_solver(name).solve(H, g, -10 * np.ones(6), 10 * np.ones(6))
        assert x is not None
        np.testing.assert_allclose(x, expected, atol=1e-6)
