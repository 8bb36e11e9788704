"""PoseHistory gives, bit for bit, what an eagerly corrected list searched with min gives."""

import random

import pytest

from joint_pd_bridge.pose_history import PoseHistory


class EagerHistory:
    """The plain version: every shift rewrites every entry, the look-up is ``min``."""

    def __init__(self, maxlen: int | None) -> None:
        self.entries: list[tuple[float, tuple[float, ...]]] = []
        self.maxlen = maxlen

    def append(self, time_s: float, *values: float) -> None:
        self.entries.append((time_s, values))
        if self.maxlen is not None and len(self.entries) > self.maxlen:
            self.entries.pop(0)

    def drop_before(self, time_s: float) -> None:
        self.entries = [entry for entry in self.entries if entry[0] >= time_s]

    def shift(self, *deltas: float) -> None:
        self.entries = [(t, tuple(v + d for v, d in zip(values, deltas, strict=True)))
                        for t, values in self.entries]

    def nearest(self, time_s: float) -> tuple[float, ...]:
        return min(self.entries, key=lambda entry: abs(entry[0] - time_s))[1]


@pytest.mark.parametrize("maxlen", [None, 7])
def test_lookups_and_lazy_corrections_match_the_eager_history(maxlen):
    rng = random.Random(5)
    lazy, eager = PoseHistory(maxlen), EagerHistory(maxlen)
    now = 0.0
    for _ in range(3000):
        # repeated times and times half-way between two entries: the ties min breaks first
        now += rng.choice([0.0, 0.001, 0.001, 0.0005, 0.002])
        values = (rng.uniform(-1, 1), rng.uniform(-1, 1))
        lazy.append(now, *values)
        eager.append(now, *values)
        if rng.random() < 0.1:
            lazy.drop_before(now - 0.01)
            eager.drop_before(now - 0.01)
        if rng.random() < 0.2:
            query = now - rng.choice([0.0, 0.00025, 0.0005, 0.003, 0.0071, 1.0])
            assert lazy.nearest(query) == eager.nearest(query)
            deltas = (rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-3, 1e-3))
            lazy.shift(*deltas)
            eager.shift(*deltas)
        assert len(lazy) == len(eager.entries)
    for query in (now, now - 0.002, now - 0.1):
        assert lazy.nearest(query) == eager.nearest(query)


def test_a_cleared_history_has_no_entry_and_forgets_its_corrections():
    history = PoseHistory()
    history.append(0.0, 1.0)
    history.shift(0.5)
    history.clear()
    assert len(history) == 0
    history.append(1.0, 2.0)
    assert history.nearest(1.0) == (2.0,)
    with pytest.raises(IndexError):
        PoseHistory().nearest(0.0)
