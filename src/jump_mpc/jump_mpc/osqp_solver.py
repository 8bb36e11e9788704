"""OSQP behind a fixed sparsity: set up once, then only values change, warm-started.

The Hessian is dense (condensed QP): its whole upper triangle is the pattern, zeros stored
explicitly, so ``update(Px=...)`` always fits. The constraint matrix ``C``'s pattern is fixed at
setup: its non-zeros plus the entries that may change (the torque rows' ``T``, stored
explicitly even while zero), whose values a solve may pass (``update(Ax=...)``). Every solve's
status is checked: only ``solved`` and ``solved inaccurate`` with a finite solution count as a
solution; anything else (iteration or time cap, infeasibility, a non-finite iterate) is a
failure, and the caller must not use the iterate.

Per solve, the compiled solver behind ``osqp.OSQP`` is called directly with the very calls (and
order) of the interface's ``update``, ``warm_start`` and ``solve``: the interface wraps them in
Python bookkeeping (bound clipping through module look-ups, a namespace of every info field,
the caches of its derivative feature, copies of the solution) that costs a third of the solve of
this small QP. ``osqp`` is pinned in ``requirements.txt``; the set-up still goes through the
interface.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from a1_robot.finite import all_finite
from jump_mpc.mpc_settings import OsqpSettings

OSQP_INFINITY = osqp.constant("OSQP_INFTY")
"""OSQP's infinity: bounds are clipped to it, as the interface's ``update`` does."""


class QpStatus(enum.Enum):
    """Outcome of one QP solve."""

    SOLVED = "solved"
    SOLVED_INACCURATE = "solved inaccurate"
    FAILED = "failed"


_ACCEPTED = {
    int(osqp.SolverStatus.OSQP_SOLVED.value): QpStatus.SOLVED,
    int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE.value): QpStatus.SOLVED_INACCURATE,
}


class QpSolverError(ValueError):
    """Matrices or vectors of the wrong shape for the solver that was set up."""


@dataclass(eq=False)
class QpSolution:
    """One solve.

    Not frozen: a frozen dataclass's ``__init__`` costs several times a plain one's, on every
    solve; nothing writes to it.

    Attributes:
        status: :class:`QpStatus`.
        solver_status: OSQP's own status text (``"maximum iterations reached"``, ...).
        x: primal solution (n,), or ``None`` unless solved.
        y: dual solution (m,), or ``None`` unless solved.
        iterations: ADMM iterations.
        solve_time_s: OSQP's run time (update + solve), s.
    """

    status: QpStatus
    solver_status: str
    x: np.ndarray | None
    y: np.ndarray | None
    iterations: int
    solve_time_s: float

    @property
    def ok(self) -> bool:
        """Whether ``x`` is a usable solution."""
        return self.status is not QpStatus.FAILED


def _upper_triangle_pattern(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return CSC ``(rows, cols, indptr)`` of a full upper triangle, column by column."""
    cols = np.repeat(np.arange(size), np.arange(1, size + 1))
    rows = np.concatenate([np.arange(j + 1) for j in range(size)])
    indptr = np.concatenate(([0], np.cumsum(np.arange(1, size + 1))))
    return rows, cols, indptr


class DenseQpSolver:
    """OSQP for ``min F^T H F / 2 + F^T b  s.t.  l <= C F <= u`` with dense ``H``, fixed ``C``.

    Args:
        constraint_matrix: ``C`` (m, n) at setup.
        settings: tolerances and caps.
        variable_entries: (m, n) bool, entries of ``C`` that a solve may change (its other
            non-zeros are fixed); ``None``: none.
    """

    def __init__(
        self,
        constraint_matrix: np.ndarray,
        settings: OsqpSettings,
        variable_entries: np.ndarray | None = None,
    ) -> None:
        constraints = np.asarray(constraint_matrix, dtype=np.float64)
        self.num_constraints, self.num_variables = constraints.shape
        pattern = constraints != 0.0
        if variable_entries is not None:
            pattern |= np.asarray(variable_entries, dtype=bool)
        a_cols, a_rows = np.nonzero(pattern.T)  # column by column: CSC order
        self._constraint_entries = a_rows * self.num_variables + a_cols
        """Flat indices of ``C``'s pattern in a C-ordered (m, n) array, in CSC order."""
        self._constraint_values = constraints.take(self._constraint_entries)
        """``C``'s values in CSC order as set up (a solve replaces the variable ones)."""
        position = {entry: index for index, entry in enumerate(self._constraint_entries.tolist())}
        variable_rows, variable_cols = (
            np.nonzero(variable_entries) if variable_entries is not None else ((), ())
        )
        self._variable_positions = np.array(
            [position[row * self.num_variables + col]
             for row, col in zip(variable_rows, variable_cols, strict=True)], dtype=np.intp)
        """Where each variable entry (row-major order) sits in ``C``'s CSC values."""
        constraint_csc = sp.csc_matrix(
            (self._constraint_values, a_rows,
             np.concatenate(([0], np.cumsum(pattern.sum(axis=0))))),
            shape=constraints.shape,
        )
        rows, cols, indptr = _upper_triangle_pattern(self.num_variables)
        n = self.num_variables
        self._upper_triangle = rows * n + cols
        """Flat indices of the pattern's entries in a C-ordered ``H``: one ``take`` per solve."""
        placeholder = np.where(rows == cols, 1.0, 0.0)
        hessian = sp.csc_matrix((placeholder, rows, indptr), shape=(n, n))
        self._solver = osqp.OSQP()
        self._solver.setup(
            hessian,
            np.zeros(n),
            constraint_csc,
            np.full(self.num_constraints, -np.inf),
            np.full(self.num_constraints, np.inf),
            verbose=False,
            polishing=False,
            warm_starting=True,
            eps_abs=settings.eps_abs,
            eps_rel=settings.eps_rel,
            max_iter=settings.max_iter,
            time_limit=settings.time_limit_s,
        )
        self._native = self._solver._solver  # the compiled solver (module doc)

    def _vector(self, name: str, value: np.ndarray, size: int) -> np.ndarray:
        array = np.asarray(value, dtype=np.float64)
        if array.shape != (size,):
            raise QpSolverError(f"{name} must have shape ({size},), got {array.shape}")
        return array

    def solve(
        self,
        hessian: np.ndarray,
        gradient: np.ndarray,
        lower: np.ndarray,
        upper: np.ndarray,
        warm_x: np.ndarray | None = None,
        warm_y: np.ndarray | None = None,
        variable_values: np.ndarray | None = None,
    ) -> QpSolution:
        """Solve with new values (``H`` only its upper triangle is read), warm-started.

        ``variable_values``: new values of ``C``'s variable entries (``variable_entries`` at
        setup, in row-major order); ``None`` keeps the current ones.

        Raises:
            QpSolverError: a shape that differs from the set-up problem's.
        """
        n, m = self.num_variables, self.num_constraints
        hessian = np.asarray(hessian, dtype=np.float64)
        if hessian.shape != (n, n):
            raise QpSolverError(f"hessian must have shape ({n}, {n}), got {hessian.shape}")
        native = self._native  # positional arguments: the bindings' own order
        native.update_data_vec(
            self._vector("gradient", gradient, n),
            np.maximum(self._vector("lower", lower, m), -OSQP_INFINITY),
            np.minimum(self._vector("upper", upper, m), OSQP_INFINITY),
        )
        constraint_values = None
        if variable_values is not None:
            constraint_values = self._constraint_values.copy()
            constraint_values[self._variable_positions] = self._vector(
                "variable_values", variable_values, len(self._variable_positions)
            )
        native.update_data_mat(hessian.take(self._upper_triangle), None, constraint_values, None)
        if warm_x is not None:
            native.warm_start(
                self._vector("warm_x", warm_x, n),
                np.zeros(m) if warm_y is None else self._vector("warm_y", warm_y, m),
            )
        native.solve()  # the status is checked below
        info = native.info
        solution = native.solution
        x, y = solution.x, solution.y  # fresh arrays (copies of the solver's) at each access
        status = _ACCEPTED.get(int(info.status_val), QpStatus.FAILED)
        if status is not QpStatus.FAILED and (
            x is None or y is None or not all_finite([*x.tolist(), *y.tolist()])
        ):
            status = QpStatus.FAILED
        if status is QpStatus.FAILED:
            x = y = None
        return QpSolution(
            status=status,
            solver_status=str(info.status),
            x=x,
            y=y,
            iterations=int(info.iter),
            solve_time_s=float(info.run_time),
        )
