"""The vehicle simulator's surge is the bluerov2 profile's dynamics (ref "Moving", "More dynamics")."""

from __future__ import annotations

import pytest

pytest.importorskip("pymavlink")

from robochat.backends._sim_model import DRAG_LENGTH, LINEAR_DRAG, surge_accel  # noqa: E402
from robochat.interpreter import dynamics  # noqa: E402
from robochat.language.profile import shipped_profile  # noqa: E402

DT = 0.01  # the simulator's step


def _t90(v: float) -> float:
    u = t = 0.0
    while u < 0.9 * v:
        u += surge_accel(u, v) * DT
        t += DT
    return t


def _coast(v: float, seconds: float) -> float:
    u, x = v, 0.0
    for _ in range(round(seconds / DT)):
        u += surge_accel(u, 0.0) * DT
        x += u * DT
    return x


def test_the_simulator_uses_the_profiles_drag() -> None:
    dyn = shipped_profile("bluerov2").dynamics
    assert dyn is not None
    assert (dyn.drag_length, dyn.linear_drag) == (DRAG_LENGTH, LINEAR_DRAG)
    assert _coast(1.033, 30.0) == pytest.approx(dynamics.coast_distance(1.033, dyn), rel=0.05)


@pytest.mark.parametrize(("v", "t90"), [(1.033, 0.365), (0.516, 0.71), (0.258, 1.28), (0.186, 1.84)])
def test_time_to_90_percent_of_speed_is_the_firmwares(v: float, t90: float) -> None:
    assert _t90(v) == pytest.approx(t90, rel=0.1)


@pytest.mark.parametrize(("v", "metres", "seconds"), [(1.033, 0.685, 4.2), (0.516, 0.52, 6.0), (0.258, 0.36, 6.0)])
def test_coasting_is_the_firmwares(v: float, metres: float, seconds: float) -> None:
    assert _coast(v, seconds) == pytest.approx(metres, rel=0.12)
    assert surge_accel(0.0, 0.0) == 0.0
