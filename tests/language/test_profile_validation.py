"""A profile cannot switch safety off (issue 13 items 3 and 5): every envelope and kinematic
value is validated when loaded, with the key and the file named."""

from __future__ import annotations

from pathlib import Path

import pytest

from robochat._resources import data_file
from robochat.errors import DataFileError
from robochat.language import load_profile

SHIPPED = data_file("profile.toml").read_text(encoding="utf-8")


def _with(tmp_path: Path, extra: str, *, replace: tuple[str, str] | None = None) -> Path:
    text = SHIPPED if replace is None else SHIPPED.replace(*replace)
    f = tmp_path / "p.toml"
    f.write_text(text + "\n" + extra + "\n")
    return f


@pytest.mark.parametrize(
    ("line", "key"),
    [
        ("max_depth = nan", "envelope.max_depth"),
        ("max_speed = nan", "envelope.max_speed"),
        ("max_mission_time = nan", "envelope.max_mission_time"),
        ("max_depth = inf", "envelope.max_depth"),
        ("max_depth = true", "envelope.max_depth"),
        ("max_depth = -1", "envelope.max_depth"),
        ("max_depth = 0", "envelope.max_depth"),
        ("max_speed = 0", "envelope.max_speed"),
        ('max_depth = "40"', "envelope.max_depth"),
        ("vertical_speed = 0", "envelope.vertical_speed"),
        ("vertical_speed = -0.3", "envelope.vertical_speed"),
        ("turn_rate = 0", "envelope.turn_rate"),
        ("turn_rate = nan", "envelope.turn_rate"),
        ("max_actions = 2.5", "envelope.max_actions"),
        ("max_actions = 0", "envelope.max_actions"),
        ("max_actions = true", "envelope.max_actions"),
        ("max_nesting = 1000", "envelope.max_nesting"),
        ("max_nesting = 0", "envelope.max_nesting"),
        ("max_nesting = nan", "envelope.max_nesting"),
    ],
)
def test_every_envelope_value_is_validated_with_its_key_and_file(tmp_path: Path, line: str, key: str) -> None:
    f = _with(tmp_path, f"[envelope]\n{line}", replace=("[envelope]", "[envelope_shipped]"))
    with pytest.raises(DataFileError) as info:
        load_profile(f)
    assert key in str(info.value) and str(f) in str(info.value)


@pytest.mark.parametrize("line", ["max_repeat = nan", "max_repeat = 2.5", "max_repeat = true", "max_repeat = -1"])
def test_limits_are_validated(tmp_path: Path, line: str) -> None:
    f = _with(tmp_path, f"[limits]\n{line}", replace=("[limits]", "[limits_shipped]"))
    with pytest.raises(DataFileError, match="limits.max_repeat"):
        load_profile(f)


BASE = """
{head}
[parameters.DURATION]
unit = "s"
default = 1
min = 0
max = 10
{params}
[actions.HOVER]
reads = ["DURATION"]
motion = "hover"
{actions}
"""


@pytest.mark.parametrize(
    ("head", "params", "actions", "key"),
    [
        ("", "[parameters]\nANGLE = 5", "", "parameters.ANGLE"),
        ("", "", "[actions]\nLIGHTS = 5", "actions.LIGHTS"),
        ("", "", '[actions.LIGHTS]\nreads = "DURATION"', "actions.LIGHTS.reads"),
        ("", "", "[actions.LIGHTS]\nreads = [1]", "actions.LIGHTS.reads"),
        ("", "", "[actions.LIGHTS]\nmotion = 3", "actions.LIGHTS.motion"),
        ("", "", "[actions.LIGHTS]\ndescription = 3", "actions.LIGHTS.description"),
        ("", "[parameters.WARP]\ndefault = 1\nmin = 0\nmax = 2\nunit = 4", "", "parameters.WARP.unit"),
        ("", "[parameters.WARP]\ndefault = true\nmin = 0\nmax = 2", "", "parameters.WARP.default"),
        ("", '[parameters."ſPIN"]\ndefault = 1\nmin = 0\nmax = 2', "", "parameters.ſPIN"),
        ("envelope = 3", "", "", "envelope"),
        ("limits = [1]", "", "", "limits"),
        ("profile = 3", "", "", "profile"),
        ("[profile]\nname = 3", "", "", "profile.name"),
    ],
)
def test_entries_of_the_wrong_type_are_data_file_errors(
    tmp_path: Path, head: str, params: str, actions: str, key: str
) -> None:
    f = tmp_path / "p.toml"
    f.write_text(BASE.format(head=head, params=params, actions=actions))
    with pytest.raises(DataFileError) as info:
        load_profile(f)
    assert key in str(info.value) and str(f) in str(info.value)


def test_negative_durations_speeds_and_depths_are_refused(tmp_path: Path) -> None:
    f = tmp_path / "p.toml"
    f.write_text(BASE.format(head="", params="", actions="").replace("min = 0", "min = -5"))
    with pytest.raises(DataFileError, match="parameters.DURATION.min"):
        load_profile(f)


def test_the_cli_refuses_a_nan_envelope_before_anything_moves(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from robochat.cli import main

    f = _with(tmp_path, "[envelope]\nmax_depth = nan", replace=("[envelope]", "[envelope_shipped]"))
    prog = tmp_path / "deep.rc"
    prog.write_text("4 5 DEPTH GOTO_DEPTH\n")
    assert main(["run", str(prog), "--profile", str(f)]) == 1
    err = capsys.readouterr().err
    assert "envelope.max_depth" in err and "Traceback" not in err


def test_the_shipped_profile_still_loads() -> None:
    prof = load_profile(data_file("profile.toml"))
    assert prof.envelope.max_depth == 40.0 and prof.envelope.max_nesting == 8
