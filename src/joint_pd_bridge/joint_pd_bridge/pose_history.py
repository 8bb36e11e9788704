"""Recent estimates by time, for late external poses: found by capture time, corrected lazily.

Pure (no rclpy), plain floats. A motion-capture pose arrives some ten milliseconds after it was
captured; the filters that fuse it (:class:`~joint_pd_bridge.state_estimator.StateEstimator`
for ``x, z``, :class:`~joint_pd_bridge.lateral_filter.LateralFilter` for ``y``) compare it with
their estimate of the capture time and then correct every kept estimate by the same amount, so
that a later pose does not see the same error again.

:class:`PoseHistory` keeps those estimates. A correction is recorded once (:meth:`shift`) and
added to an entry when the entry is read, in the order the corrections came: the same float
additions as adding each to every entry at once, without rewriting a hundred entries per pose.
The look-up (:meth:`nearest`) is the first entry of least ``|time - t|``, as ``min`` over the
entries gives it, found from the newest end (the times do not decrease, so the distances fall
and then rise, and a late pose is near the end).
"""

from __future__ import annotations

from collections import deque


class PoseHistory:
    """Time-stamped values (non-decreasing times), corrected lazily (module docstring).

    Args:
        maxlen: the most entries kept (the oldest dropped), ``None``: no bound.
    """

    def __init__(self, maxlen: int | None = None) -> None:
        self._entries: deque[tuple[float, tuple[float, ...], int]] = deque(maxlen=maxlen)
        """(time, values when appended, corrections counted then)."""
        self._shifts: list[tuple[float, ...]] = []
        self._first_shift = 0
        """The count of corrections before ``_shifts[0]``."""

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def maxlen(self) -> int | None:
        """The bound on the entries (``None``: none)."""
        return self._entries.maxlen

    def clear(self) -> None:
        """Forget every entry and correction."""
        self._entries.clear()
        self._shifts.clear()
        self._first_shift = 0

    def append(self, time_s: float, *values: float) -> None:
        """Keep ``values`` at ``time_s`` (not before the newest entry's time)."""
        self._entries.append((time_s, values, self._first_shift + len(self._shifts)))

    def drop_before(self, time_s: float) -> None:
        """Forget the entries older than ``time_s``."""
        entries = self._entries
        while entries and entries[0][0] < time_s:
            entries.popleft()

    def shift(self, *deltas: float) -> None:
        """Add ``deltas`` to every kept entry's values (when it is read)."""
        entries = self._entries
        if not entries:
            self.clear()
            return
        oldest = entries[0][2]  # corrections the oldest entry does not need any more
        if oldest > self._first_shift:
            del self._shifts[: oldest - self._first_shift]
            self._first_shift = oldest
        self._shifts.append(deltas)

    def nearest(self, time_s: float) -> tuple[float, ...]:
        """Return the corrected values of the first entry of least ``|time - time_s|``.

        Raises:
            IndexError: if there is no entry.
        """
        entries = self._entries
        newest = len(entries) - 1
        best, best_distance = newest, abs(entries[newest][0] - time_s)
        for index in range(newest - 1, -1, -1):
            distance = abs(entries[index][0] - time_s)
            if distance > best_distance:
                break
            best, best_distance = index, distance
        _, values, applied = entries[best]
        for deltas in self._shifts[applied - self._first_shift :]:
            values = tuple([value + delta for value, delta in zip(values, deltas, strict=True)])
        return values
