"""The linear solve of ``isph-ppe``'s pressure Poisson equation, K p = b, with scipy.sparse.

K is symmetric positive definite for the composite Laplacian (``laplacian = "composite"``)
and for the Morris Laplacian of one fluid; with fluids of different densities the Morris
matrix is not symmetric.  Solvers (option ``linear_solver``):

* ``"cg"``: conjugate gradients (Hestenes & Stiefel 1952) with the Jacobi preconditioner;
  BiCGSTAB (van der Vorst 1992) where K is not symmetric;
* ``"amg"``: the same Krylov method preconditioned by one V-cycle of smoothed-aggregation
  algebraic multigrid (pyamg; Vanek, Mandel & Brezina 1996), its hierarchy built every step;
* ``"direct"``: sparse LU (SuperLU), exact to rounding (for tests and small cases).

Each solve starts from the last step's pressure and stops at ||b - K p|| <= tol ||b||; a
solve that does not get there within its iteration cap is counted (``correction_converged``
0 in the diagnostics, ``unconverged_pressure_solves`` in the run's info) and the run goes on
with its last iterate.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

SOLVERS = ("cg", "amg", "direct")


def amg_available() -> bool:
    try:
        import pyamg  # noqa: F401
    except ImportError:
        return False
    return True


class PressureSolver:
    def __init__(self, kind: str, tol: float, max_iterations: int):
        if kind not in SOLVERS:
            raise ValueError(f"linear solver must be one of {', '.join(SOLVERS)}, got {kind!r}")
        self.kind = kind
        self.tol = tol
        self.max_iterations = max_iterations

    def solve(self, k: sp.csr_matrix, b: np.ndarray, x0: np.ndarray, symmetric: bool) -> tuple[np.ndarray, int, bool]:
        """(p, iterations, converged) of K p = b."""
        m = b.shape[0]
        if m == 0:
            return np.zeros(0), 0, True
        if not np.any(b):
            return np.zeros(m), 0, True
        if self.kind == "direct":
            x = spla.splu(k.tocsc(), permc_spec="COLAMD").solve(b)
            return x, 1, bool(np.all(np.isfinite(x)))
        if self.kind == "amg":
            import pyamg

            ml = pyamg.smoothed_aggregation_solver(k, symmetry="symmetric" if symmetric else "nonsymmetric",
                                                   max_coarse=200)
            precond = ml.aspreconditioner(cycle="V")
        else:
            inv_diag = 1.0 / k.diagonal()
            precond = spla.LinearOperator((m, m), matvec=lambda v: inv_diag * v, dtype=np.float64)
        count = [0]

        def tick(_):
            count[0] += 1

        method = spla.cg if symmetric else spla.bicgstab
        x, info = method(k, b, x0=x0, rtol=self.tol, atol=0.0, maxiter=self.max_iterations, M=precond,
                         callback=tick)
        return x, count[0], info == 0
