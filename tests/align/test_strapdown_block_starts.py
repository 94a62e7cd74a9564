"""The strapdown's block-start recurrence in Python floats gives numpy's quaternion product and norm to the bit."""

from __future__ import annotations

import numpy as np

from ins_testbed.align.quaternions import quat_mul
from ins_testbed.align.strapdown import _block_starts


def test_block_starts_are_numpys_products_and_norms_bit_for_bit():
    rng = np.random.default_rng(7)
    for scale in (1e-9, 1e-4, 1.0, 1e3):
        q0 = rng.standard_normal(4)
        q0 /= np.sqrt(np.sum(q0 * q0))
        ends = scale * rng.standard_normal((50, 4))
        expected = [q0]
        for e in ends:  # the array form: quat_mul, then s / sqrt(sum(s * s))
            s = quat_mul(expected[-1], e)
            expected.append(s / np.sqrt(np.sum(s * s)))
        got = np.array(_block_starts(q0, ends))
        assert got.shape == (51, 4)
        assert np.array_equal(got, np.array(expected)), scale
