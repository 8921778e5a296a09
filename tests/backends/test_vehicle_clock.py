"""The link's estimate of the vehicle's clock never steps back, except across a reboot."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("pymavlink")

from robochat.backends import _mavlink_link as link  # noqa: E402


class _Wall:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_a_sample_behind_the_extrapolation_does_not_step_the_clock_back(monkeypatch) -> None:
    wall = _Wall()
    monkeypatch.setattr(link.time, "monotonic", wall)
    clock = link.VehicleClock()
    for i in range(5):  # a 4x speed-up: 0.4 vehicle s per 0.1 wall s
        clock.update(10.0 + 0.4 * i, wall.t)
        wall.t += 0.1
    ahead = clock.now()  # extrapolated past the last sample
    clock.update(ahead - 0.02, wall.t)  # a late packet stamped a little earlier
    assert clock.now() >= ahead


def test_a_reboot_starts_the_clock_again(monkeypatch) -> None:
    wall = _Wall()
    monkeypatch.setattr(link.time, "monotonic", wall)
    clock = link.VehicleClock()
    clock.update(500.0, wall.t)
    assert clock.now() == pytest.approx(500.0)
    wall.t += 0.1
    clock.update(2.0, wall.t)  # booted again
    assert clock.now() == pytest.approx(2.0)


@given(st.lists(st.tuples(st.floats(0.0, 0.3), st.floats(-0.05, 0.5)), min_size=1, max_size=60))
def test_now_never_decreases_between_reboots(steps) -> None:
    wall = _Wall()
    clock = link.VehicleClock()
    original = link.time.monotonic
    link.time.monotonic = wall
    try:
        boot, last = 20.0, -1.0
        for dwall, dboot in steps:
            wall.t += dwall
            boot = max(0.0, boot + dboot)  # jitter: a sample may be a little behind the previous one
            clock.update(boot, wall.t)
            now = clock.now()
            assert now >= last
            last = now
    finally:
        link.time.monotonic = original
