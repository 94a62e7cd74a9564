"""Tall matrix products on the calling thread (:func:`rows_product`) and a cross product's index orders.

OpenBLAS spreads a product of more than 2^18 multiply-adds over its threads, which then spin: several times the
CPU time of the product itself for the run loop's tall-by-small products (a chunk's steps by 3 x 3 or 3 x nv).
Cut into blocks of rows below that size, each product runs on the calling thread alone, whatever the process's
BLAS threads (the command line asks for one, :mod:`ins_testbed.cli`; a library user's process may have many).
"""

from __future__ import annotations

import numpy as np

#: Index orders for a cross product written out: (a x b)_i = a_(i+1) b_(i+2) - a_(i+2) b_(i+1), as
#: ``a[YZX] * b[ZXY] - a[ZXY] * b[YZX]`` (np.cross's own products and differences, without its overhead).
YZX, ZXY = [1, 2, 0], [2, 0, 1]

#: Multiply-adds of one matrix product that OpenBLAS runs on the calling thread alone (its threshold is 2^18).
BLAS_ONE_THREAD = 1 << 17


def rows_product(a: np.ndarray, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``a @ b`` for a tall ``a`` (n, k) and a small ``b`` (k, m), in blocks of rows, into ``out`` (n, m; any
    strides, e.g. columns of a wider array) where given."""
    if out is None:
        out = np.empty((a.shape[0], b.shape[1]))
    rows = max(1, BLAS_ONE_THREAD // (a.shape[1] * b.shape[1]))
    for s in range(0, a.shape[0], rows):
        np.matmul(a[s : s + rows], b, out=out[s : s + rows])
    return out
