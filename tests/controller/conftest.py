"""Shared fixtures of the controller tests: a standard two-pad grasp of the transport box."""

import numpy as np
import pytest

from controller.contact_qp import grasp_from_pads


def pad_frame(normal, along=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Pad axes whose z is ``normal`` (into the box) and whose x is ``along``."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    x = np.asarray(along, float) - (np.asarray(along, float) @ n) * n
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


def box_grasp(half_width=0.125):
    """Pads on the box's -y and +y faces, pressing towards the centre."""
    return grasp_from_pads([((0.0, -half_width, 0.0), pad_frame((0, 1, 0))),
                            ((0.0, half_width, 0.0), pad_frame((0, -1, 0)))])


@pytest.fixture
def grasp():
    return box_grasp()
