"""Joint acceleration and jerk ratings of the arms, which a URDF does not carry.

A URDF ``<limit>`` has position, velocity and effort only (the Panda's in example-robot-data:
``lower upper velocity effort``, no acceleration), so the hold brake (trajectory/brake.py) takes
the ratings from the manufacturer, per robot of footteleop/robot/catalog.py:

    panda   acceleration 15, 7.5, 10, 12.5, 15, 20, 20 rad/s^2
            jerk 7500, 3750, 5000, 6250, 7500, 10000, 10000 rad/s^3
            (velocity 2.175 x 4, 2.61 x 3 rad/s, as the URDF)

Source: libfranka ``include/franka/rate_limiting.h`` (``kMaxJointAcceleration``,
``kMaxJointJerk``, each minus ``kLimitEps`` = 1e-3) and Franka's "Robot and interface
specifications" (frankaemika.github.io/docs/control_parameters.html, "Limits for Panda"): the
FCI aborts a joint command whose acceleration or jerk leaves these bounds (necessary
conditions). A robot with no rating here gets ASSUMED values (the lowest Panda ones on every
joint) and says so in the report; set ``[stop] joint_a_max``/``joint_j_max`` from its datasheet.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class JointRatings:
    """acceleration (n,) rad/s^2, jerk (n,) rad/s^3; source: where they come from."""

    acceleration: np.ndarray
    jerk: np.ndarray
    source: str
    assumed: bool = False


_FRANKA = ("libfranka rate_limiting.h kMaxJointAcceleration/kMaxJointJerk; Franka 'Robot and "
           "interface specifications', Limits for Panda")

#: robot name (catalog) -> (acceleration rad/s^2, jerk rad/s^3, source)
RATINGS = {
    "panda": ((15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
              (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0), _FRANKA),
}
#: where no rating is on file: the lowest Panda rating on every joint (an assumption)
ASSUMED_A, ASSUMED_J = 7.5, 3750.0


def joint_ratings(robot: str, nq: int) -> JointRatings:
    """The ratings of ``robot`` (catalog name) for its ``nq`` joints; assumed ones otherwise."""
    r = RATINGS.get(str(robot))
    if r is not None and len(r[0]) == nq:
        return JointRatings(np.array(r[0]), np.array(r[1]), f"{robot}: {r[2]}")
    return JointRatings(np.full(nq, ASSUMED_A), np.full(nq, ASSUMED_J),
                        f"{robot}: no rating on file, ASSUMED {ASSUMED_A} rad/s^2 and "
                        f"{ASSUMED_J} rad/s^3 per joint (set [stop] joint_a_max, joint_j_max)",
                        assumed=True)
