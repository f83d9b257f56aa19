"""A body's world pose and Jacobian as DART has them now (for tests, viewers, estimators)."""

from __future__ import annotations

import numpy as np


def world_pose(body) -> np.ndarray:
    """4x4 world pose of a body node (a copy)."""
    return np.asarray(body.getWorldTransform().matrix()).copy()


def world_jacobian(body, dofs: int = 7) -> np.ndarray:
    """6 x dofs Jacobian [v; w] of a body node's origin, world frame, for its skeleton's first
    ``dofs`` degrees of freedom (DART's own order is [w; v])."""
    J = np.asarray(body.getWorldJacobian(np.zeros(3)))[:, :dofs]
    return np.vstack([J[3:], J[:3]])
