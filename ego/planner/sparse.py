"""The QP's sparse matrices: a fixed pattern with per-entry positions, and products with
values in that pattern (docs/planner.md "The QP")."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

try:                     # scipy's own sparse matrix-vector kernels, without building matrices
    from scipy.sparse import _sparsetools
except ImportError:      # pragma: no cover - a scipy without them: through the matrix classes
    _sparsetools = None


def csc_with_perm(rows: np.ndarray, cols: np.ndarray, shape) -> tuple[sp.csc_matrix, np.ndarray]:
    """CSC matrix of the pattern and the permutation from entry order to CSC data order."""
    M = sp.coo_matrix((np.arange(1, len(rows) + 1, dtype=float), (rows, cols)), shape=shape).tocsc()
    M.sort_indices()
    if M.nnz != len(rows):
        raise ValueError("duplicate entries in the QP pattern")
    return M, M.data.astype(np.int64) - 1


def matvec(M: sp.csc_matrix, data: np.ndarray, x: np.ndarray, transposed: bool = False) -> np.ndarray:
    """(M with the values `data`) @ x, or its transpose @ x: the kernels that
    `csc_matrix((data, M.indices, M.indptr)) @ x` and `... .T @ x` run, without building the
    matrices (the same sums in the same order)."""
    m, n = M.shape
    if _sparsetools is None:                         # pragma: no cover
        Md = sp.csc_matrix((data, M.indices, M.indptr), shape=M.shape)
        return (Md.T if transposed else Md) @ x
    if transposed:
        y = np.zeros(n)
        _sparsetools.csr_matvec(n, m, M.indptr, M.indices, data, x, y)
    else:
        y = np.zeros(m)
        _sparsetools.csc_matvec(m, n, M.indptr, M.indices, data, x, y)
    return y
