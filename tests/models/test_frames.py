"""Quaternions to DCMs: the component-by-component normalisation gives the bits of numpy's norm."""

import numpy as np
import pytest

from ins_testbed.models.frames import quat_to_dcm


def _reference(q_wxyz: np.ndarray) -> np.ndarray:
    """The DCM written from ``q / np.linalg.norm(q, axis=-1)``, element by element."""
    q = q_wxyz / np.linalg.norm(q_wxyz, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return np.moveaxis(np.array(rows), (0, 1), (-2, -1))


@pytest.mark.parametrize("shape", [(4,), (500, 4), (3, 7, 4)])
def test_quat_to_dcm_is_the_normalised_formula_bit_for_bit(shape):
    rng = np.random.default_rng(len(shape))
    for scale in (1.0, 1e-3, 1e3):
        q = rng.standard_normal(shape) * scale
        assert np.array_equal(quat_to_dcm(q), _reference(q))
    rows = rng.standard_normal((500, 23))  # strided columns, as the run loop's sensor rows give them
    assert np.array_equal(quat_to_dcm(rows[:, 4:8]), _reference(rows[:, 4:8]))


def test_quat_to_dcm_is_a_rotation():
    q = np.random.default_rng(1).standard_normal((100, 4))
    r = quat_to_dcm(q)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-14)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-14)
