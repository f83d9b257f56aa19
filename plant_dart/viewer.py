"""The scene's collision shapes for a viewer, as DART has them posed now."""

from __future__ import annotations

import dartpy as dart
import numpy as np


def collision_shapes(world) -> list[tuple]:
    """Every collision shape of every skeleton: (skeleton/body, kind, size, 4x4 world pose),
    kind ``box`` (size: full extents) or ``cylinder`` (size: radius, length along the
    shape's z); other kinds are left out."""
    out = []
    for i in range(world.getNumSkeletons()):
        sk = world.getSkeleton(i)
        for b in range(sk.getNumBodyNodes()):
            bn = sk.getBodyNode(b)
            for sn in bn.getShapeNodes():
                shape = sn.getShape()
                T = np.asarray(sn.getWorldTransform().matrix()).copy()
                if isinstance(shape, dart.dynamics.BoxShape):
                    out.append((f"{sk.getName()}/{bn.getName()}", "box",
                                np.asarray(shape.getSize()).copy(), T))
                elif isinstance(shape, dart.dynamics.CylinderShape):
                    out.append((f"{sk.getName()}/{bn.getName()}", "cylinder",
                                np.array([shape.getRadius(), shape.getHeight()]), T))
    return out
