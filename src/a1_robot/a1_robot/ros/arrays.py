"""``std_msgs/Float64MultiArray`` <-> the plain layouts of :mod:`a1_robot.interfaces`.

Every labelled array of the graph (``/jump/reference``, ``/jump/tracker_state``,
``/jump/mpc_torque``, ``/a1/contacts``) is encoded and decoded by the pure functions of
``interfaces.py``; these two functions only move the parts in and out of the ROS message.
"""

from __future__ import annotations

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from a1_robot.interfaces import ArrayLayout, MultiArrayDim, decode_channels, encode_channels


def float64_multi_array(
    dims: list[MultiArrayDim], data_offset: int, data: np.ndarray
) -> Float64MultiArray:
    """Return the message of an encoded layout (``dims, data_offset, data``)."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=d.label, size=d.size, stride=d.stride)
                      for d in dims]
    msg.layout.data_offset = data_offset
    msg.data = np.asarray(data, dtype=np.float64)
    return msg


def multi_array_parts(msg: Float64MultiArray) -> tuple[list[MultiArrayDim], int, np.ndarray]:
    """Return ``(dims, data_offset, data)`` of a message, for the ``interfaces`` decoders."""
    dims = [MultiArrayDim(d.label, d.size, d.stride) for d in msg.layout.dim]
    return dims, int(msg.layout.data_offset), np.asarray(msg.data, dtype=np.float64)


def channels_message(layout: ArrayLayout, values: np.ndarray) -> Float64MultiArray:
    """Return the one-sample message of ``layout`` holding ``values``."""
    return float64_multi_array(*encode_channels(layout, values))


def channels_of(layout: ArrayLayout, msg: Float64MultiArray) -> np.ndarray:
    """Return the values of a one-sample message of ``layout``.

    Raises:
        a1_robot.interfaces.ArrayLayoutError: the message is not of ``layout``.
    """
    return decode_channels(layout, *multi_array_parts(msg))
