"""Both experiments' box paths stay inside both arms' reach and joint limits."""

import numpy as np
import pytest

from plant_dart.params import PlantParams
from plant_dart.scene import ARM_JOINTS, build_world, pad_target, solve_ik


@pytest.mark.parametrize("start, end", [((0.30, 0.0, 0.30), (0.72, 0.0, 0.35)),
                                        ((0.55, 0.0, 0.25), (0.30, 0.0, 0.50))],
                         ids=["experiment_a", "experiment_b"])
def test_box_path_is_reachable_with_margin_to_the_joint_limits(start, end):
    h = build_world(PlantParams(box_position=start, table=False))
    for name, side in (("left", 1), ("right", -1)):
        sk = h["arms"][name]
        lo = np.array([sk.getJoint(j).getPositionLowerLimit(0) for j in ARM_JOINTS])
        hi = np.array([sk.getJoint(j).getPositionUpperLimit(0) for j in ARM_JOINTS])
        q = sk.getPositions()[:7].copy()
        for s in np.linspace(0.0, 1.0, 26):
            pos = np.asarray(start) + s * (np.asarray(end) - np.asarray(start))
            R, p = pad_target(PlantParams(box_position=tuple(pos)), side)
            qn = solve_ik(sk, R, p, [q])[:7]  # continued from the previous pose
            assert np.abs(qn - q).max() < 0.3, f"{name}: joint jump at {pos}"
            q = qn
            assert np.min(np.minimum(q - lo, hi - q)) > 0.2, f"{name}: near a limit at {pos}"
