"""Shared fixtures of the controller tests: a standard two-pad grasp of the transport box."""

import pytest

from controller.contact_qp import two_pad_grasp


def box_grasp(half_width=0.125):
    """Pads on the box's -y and +y faces, pressing towards the centre."""
    return two_pad_grasp(half_width)


@pytest.fixture
def grasp():
    return box_grasp()
