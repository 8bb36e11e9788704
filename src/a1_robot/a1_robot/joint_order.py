"""Joint orders of the A1 in its three worlds, and the maps between them.

- SDK order (the wire, ``A1_LOWLEVEL.md``): FR, FL, RR, RL, each hip, thigh, calf: motor 0..11.
- Pinocchio order (as it loads example-robot-data's URDF): FL, FR, RL, RR.
- MuJoCo order: whatever order the model builder created the joints in; the builder reports
  the names, and :func:`permutation` maps between any two name lists.

A map ``p = permutation(src, dst)`` is an index array with ``x_dst = x_src[p]``.
Everything here is a pure function of names: no order is assumed where it can be read.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

LEGS_SDK: tuple[str, ...] = ("FR", "FL", "RR", "RL")
"""Leg order of the SDK (also the order of ``footForce``)."""
LEG_PAIR: tuple[int, ...] = tuple(0 if leg[0] == "F" else 1 for leg in LEGS_SDK)
"""Per SDK leg, its planar pair: 0 front, 1 rear."""
LEG_SIDE: tuple[float, ...] = tuple(1.0 if leg[1] == "L" else -1.0 for leg in LEGS_SDK)
"""Per SDK leg, the sign of its side's ``y``: +1 left, -1 right."""

JOINTS_PER_LEG: tuple[str, ...] = ("hip", "thigh", "calf")

SDK_JOINT_NAMES: tuple[str, ...] = tuple(
    f"{leg}_{joint}_joint" for leg in LEGS_SDK for joint in JOINTS_PER_LEG
)
"""The 12 URDF joint names in SDK motor order (motor index = position in this tuple)."""

NUM_MOTORS = len(SDK_JOINT_NAMES)


def permutation(src: Sequence[str], dst: Sequence[str]) -> np.ndarray:
    """Return ``p`` such that ``x_dst = x_src[p]`` for vectors ordered by ``src`` and ``dst``.

    Raises:
        ValueError: if the two lists do not hold the same names exactly once each.
    """
    if sorted(src) != sorted(dst) or len(set(src)) != len(src):
        raise ValueError(f"joint name lists differ: {list(src)} vs {list(dst)}")
    index = {name: i for i, name in enumerate(src)}
    return np.array([index[name] for name in dst], dtype=np.intp)


class JointOrderMap:
    """Converts 12-vectors between SDK order and another ordering given by joint names."""

    def __init__(self, other_names: Sequence[str]) -> None:
        self.other_names = tuple(other_names)
        self.sdk_to_other = permutation(SDK_JOINT_NAMES, self.other_names)
        self.other_to_sdk = permutation(self.other_names, SDK_JOINT_NAMES)

    def to_sdk(self, x_other: np.ndarray) -> np.ndarray:
        """Reorder a (..., 12) array from the other order to SDK order.

        Raises:
            ValueError: if the last axis is not 12 long.
        """
        return self._checked(x_other)[..., self.other_to_sdk]

    def from_sdk(self, x_sdk: np.ndarray) -> np.ndarray:
        """Reorder a (..., 12) array from SDK order to the other order.

        Raises:
            ValueError: if the last axis is not 12 long.
        """
        return self._checked(x_sdk)[..., self.sdk_to_other]

    @staticmethod
    def _checked(x: np.ndarray) -> np.ndarray:
        array = np.asarray(x)
        if array.ndim == 0 or array.shape[-1] != NUM_MOTORS:
            raise ValueError(
                f"expected an array whose last axis has {NUM_MOTORS} joints, got shape "
                f"{array.shape}"
            )
        return array
