"""Box-constrained QP solvers for the inverse kinematics, behind one small interface.

Each IK iteration solves, for the joint step x,

    min_x 0.5 x^T H x + g^T x  s.t.  lower <= x <= upper.

Backends come from a registry keyed by name:

- `daqp` (default): DAQP through its own Python API. Calling it through qpsolvers costs 15-20 us
  more per solve (problem checks and conversions, measured on the 2-core reference machine),
  as much as the whole rest of an iteration, so the default path skips that layer.
- `osqp`, `proxqp` and any other solver qpsolvers finds installed: through `qpsolvers`.
  OSQP is an inexact (ADMM) solver: its steps are clipped back into the bounds.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any, Protocol

import daqp
import numpy as np
import qpsolvers
import scipy.sparse

from prunebot.errors import NotFoundError

DEFAULT_QP_SOLVER = "daqp"


class BoxQPSolver(Protocol):
    """Solves  min 0.5 x^T H x + g^T x  s.t.  lower <= x <= upper."""

    name: str

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> np.ndarray | None:
        """The minimiser, shape (n,), inside the bounds up to round-off; None on failure."""
        ...


class DaqpBoxQP:
    """DAQP's dual active-set method called directly (simple bounds, no general constraints)."""

    name = "daqp"

    def __init__(self) -> None:
        self._no_rows = np.zeros((0, 0))
        self._sense: np.ndarray | None = None

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> np.ndarray | None:
        """See `BoxQPSolver.solve`."""
        n = g.shape[0]
        if self._sense is None or self._sense.shape[0] != n:
            self._sense = np.zeros(n, dtype=np.int32)
            self._no_rows = np.zeros((0, n))
        x, _, exitflag, _ = daqp.solve(H, g, self._no_rows, upper, lower, self._sense)
        if exitflag < 1:
            return None
        return np.asarray(x)


# Per-solver options: IK steps must be accurate to well below the IK tolerance (1e-5), far tighter
# than OSQP's defaults (1e-3); OSQP also takes its matrix in sparse form.
_SOLVER_OPTIONS: dict[str, dict[str, Any]] = {
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "raise_error": False},
    "proxqp": {"eps_abs": 1e-10},
}
_SPARSE_SOLVERS = {"osqp"}


class QpsolversBoxQP:
    """Any solver known to qpsolvers; the solution is clipped into the bounds."""

    def __init__(self, solver: str) -> None:
        self.name = solver
        self._options = _SOLVER_OPTIONS.get(solver, {})
        self._sparse = solver in _SPARSE_SOLVERS

    def solve(
        self, H: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray
    ) -> np.ndarray | None:
        """See `BoxQPSolver.solve`."""
        P = scipy.sparse.csc_matrix(H) if self._sparse else H
        problem = qpsolvers.Problem(P, g, lb=lower, ub=upper)
        solution = qpsolvers.solve_problem(problem, solver=self.name, **self._options)
        if not solution.found or solution.x is None:
            return None
        x: np.ndarray = np.clip(np.asarray(solution.x), lower, upper)
        return x


def _registry() -> dict[str, Callable[[], BoxQPSolver]]:
    backends: dict[str, Callable[[], BoxQPSolver]] = {"daqp": DaqpBoxQP}
    for solver in qpsolvers.available_solvers:
        backends.setdefault(solver, functools.partial(QpsolversBoxQP, solver))
    return backends


def available_qp_solvers() -> list[str]:
    """Names accepted by `make_qp_solver` on this installation."""
    return sorted(_registry())


def make_qp_solver(name: str = DEFAULT_QP_SOLVER) -> BoxQPSolver:
    """A fresh solver by name; NotFoundError lists the installed ones."""
    backends = _registry()
    if name not in backends:
        raise NotFoundError("QP solver", name, backends)
    return backends[name]()
