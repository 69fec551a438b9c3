"""
Block-matrix assembly shared by the LMI designs, on numpy values or cvxpy expressions.

One assembler builds an LMI both as a cvxpy constraint (for the solver) and as a numpy
matrix (for the independent certificate), so the two can never disagree.
"""

from __future__ import annotations

from typing import Any

import cvxpy as cp
import numpy as np


class NumpyOps:
    """numpy back-end: evaluate blocks of numbers."""

    kron = staticmethod(np.kron)
    bmat = staticmethod(np.block)


class CvxpyOps:
    """cvxpy back-end: build blocks of expressions."""

    kron = staticmethod(cp.kron)
    bmat = staticmethod(cp.bmat)


def symmetric(blocks: dict, dims: list, ops) -> Any:
    """
    Assemble the symmetric block matrix whose upper blocks are ``blocks[(i, j)]``.

    Missing blocks are zero; a lower block ``(j, i)`` is the transpose of ``(i, j)``.
    """
    rows = []
    for i, di in enumerate(dims):
        row = []
        for j, dj in enumerate(dims):
            if (i, j) in blocks:
                row.append(blocks[(i, j)])
            elif (j, i) in blocks:
                row.append(blocks[(j, i)].T)
            else:
                row.append(np.zeros((di, dj)))
        rows.append(row)
    return ops.bmat(rows)
