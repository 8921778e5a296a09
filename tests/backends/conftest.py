"""A simulated ArduSub vehicle on 127.0.0.1 (ephemeral ports), started and stopped by each test."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import pytest

SPEEDUP = 10.0  # vehicle seconds per wall second; the backend times everything on the vehicle's clock


@pytest.fixture
def vehicle() -> Iterator[Callable[..., Any]]:
    """``vehicle(**SimConfig fields)``: a started simulator (fast: ready at once, 10x speed-up)."""
    pytest.importorskip("pymavlink")
    from robochat.backends.mavlink_sim import SimConfig, VehicleSimulator

    made: list[VehicleSimulator] = []

    def make(**kw: object) -> VehicleSimulator:
        kw.setdefault("speedup", SPEEDUP)
        kw.setdefault("ready_after", 0.5)
        kw.setdefault("align_after", 0.6)  # the cold boot is its own test
        sim = VehicleSimulator(SimConfig(**kw)).start()  # type: ignore[arg-type]
        made.append(sim)
        return sim

    yield make
    for sim in made:
        sim.stop()


@pytest.fixture
def backend() -> Iterator[Callable[..., Any]]:
    """``backend(url, **settings)``: a MavlinkBackend closed after the test."""
    pytest.importorskip("pymavlink")
    from robochat.backends.mavlink import MavlinkBackend

    made: list[MavlinkBackend] = []

    def make(url: str, **kw: object) -> MavlinkBackend:
        kw.setdefault("heartbeat_timeout", 3.0)
        b = MavlinkBackend(url, **kw)
        made.append(b)
        return b

    yield make
    for b in made:
        b.close()
