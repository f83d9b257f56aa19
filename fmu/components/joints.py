"""The arms' joint-position inputs and the home pose they start at.

Every component with kinematics takes both arms' joint positions as inputs ``q_l``, ``q_r``
(7 each, rad). Their declared start is a home pose, not zeros: at q = 0 the Gen3 stands
straight up and its pads are nowhere near a box, so a contact QP, a grip or an EMPC fed the
zero pose works on a grasp that does not exist (the contact QP's default run gave 7.63 N
other wrenches than with the home pose). The home pose is the arms holding the box at the
start of experiment A (its first recorded step, rounded to 0.1 mrad). It is the start an FMU
of any of these components declares, Python or native; in a run every input is connected,
so a run never reads it.
"""

from __future__ import annotations

from ..component import Variable

#: joint positions (rad) of the left and right arm holding the box (module docstring)
HOME = {"q_l": (0.0126, 1.0079, 0.0077, 2.3121, 1.5883, 1.5674, 1.3924),
        "q_r": (-0.0807, 1.0078, -0.1296, 2.306, -1.7377, 1.4892, -1.3873)}
_SIDE = {"q_l": "left", "q_r": "right"}


def joint_inputs() -> tuple[Variable, ...]:
    """The inputs ``q_l`` and ``q_r``, starting at :data:`HOME`."""
    return tuple(Variable(n, "input", 7, "rad", f"{_SIDE[n]} arm joint positions",
                          start=HOME[n]) for n in HOME)
