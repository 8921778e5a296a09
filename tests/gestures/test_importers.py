"""Importers of real data: $1 XML logs and mid-air JSON (folders and .tar.xz)."""

from __future__ import annotations

import json
import tarfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from robochat.errors import DataFileError, SourceError
from robochat.gestures.data.importers import FREE_MARKER, ORIGIN_MARKER, import_dollar_xml, import_midair_json
from robochat.gestures.observation import iter_dataset, read_csv

XML = """\ufeff<?xml version="1.0" encoding="utf-8" standalone="yes"?>
<Gesture Name="{name}" Subject="{subject}" Speed="{speed}" Number="1" NumPts="{n}" Millseconds="48">
{points}
</Gesture>
"""


def _xml(path: Path, name: str, pts: list[tuple[int, int, int]], subject: str = "2", speed: str = "medium") -> Path:
    body = "\n".join(f'  <Point X="{x}" Y="{y}" T="{t}" />' for x, y, t in pts)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(XML.format(name=name, subject=subject, speed=speed, n=len(pts), points=body), encoding="utf-8")
    return path


PTS = [(10, 20, 1000), (14, 25, 1016), (20, 31, 1032), (27, 30, 1048)]


def test_dollar_xml_layout_times_and_markers(tmp_path: Path) -> None:
    _xml(tmp_path / "src/s02/medium/triangle01.xml", "triangle01", PTS)
    _xml(tmp_path / "src/s02/fast/triangle01.xml", "triangle01", PTS, speed="fast")
    _xml(tmp_path / "src/s03/medium/left_sq_bracket10.xml", "left_sq_bracket10", PTS, subject="3")
    summary = import_dollar_xml(tmp_path / "src", tmp_path / "out")
    assert summary.samples == 3
    assert summary.users == ("s02-fast", "s02-medium", "s03-medium")
    assert summary.gestures == ("left_sq_bracket", "triangle")
    obs = read_csv(tmp_path / "out/s02-medium/triangle/01.csv")
    assert (tmp_path / "out/s03-medium/left_sq_bracket/10.csv").is_file()
    free, origin = obs.track(FREE_MARKER), obs.track(ORIGIN_MARKER)
    assert np.allclose(free[:, 0], [0.0, 0.016, 0.032, 0.048])
    assert np.allclose(free[:, 1:], [(x, y) for x, y, _ in PTS])
    assert np.allclose(origin[:, 0], free[:, 0])
    assert np.ptp(origin[:, 1]) == 0 and np.ptp(origin[:, 2]) == 0


def test_dollar_xml_by_subject_and_folder_names(tmp_path: Path) -> None:
    p = _xml(tmp_path / "src/s04/slow/x03.xml", "x03", PTS)
    p.write_text(p.read_text(encoding="utf-8").replace('Subject="2" Speed="medium" ', ""), encoding="utf-8")
    import_dollar_xml(tmp_path / "src", tmp_path / "a")
    assert (tmp_path / "a/s04-slow/x/03.csv").is_file()
    import_dollar_xml(p, tmp_path / "b", by_speed=False)
    assert (tmp_path / "b/s04/x/03.csv").is_file()


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("<Gesture Name='x01'><Point X='1' Y='2' T='3'>", "not well-formed"),
        ("<Gesture Name='x01'></Gesture>", "no <Point>"),
        ("<Gesture Name='x01'><Point X='1' Y='a' T='3'/></Gesture>", "non-numeric"),
        ("<Gesture Name='x01'><Point X='1' T='3'/></Gesture>", "no Y"),
        ("<Stroke/>", "expected <Gesture>"),
    ],
)
def test_dollar_xml_errors_name_the_file(tmp_path: Path, text: str, reason: str) -> None:
    bad = tmp_path / "bad01.xml"
    bad.write_text(text, encoding="utf-8")
    with pytest.raises(DataFileError, match=reason) as info:
        import_dollar_xml(bad, tmp_path / "out")
    assert "bad01.xml" in str(info.value)


def test_missing_sources_are_source_errors(tmp_path: Path) -> None:
    with pytest.raises(SourceError):
        import_dollar_xml(tmp_path / "nothing", tmp_path / "out")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SourceError, match="nothing imported"):
        import_midair_json(tmp_path / "empty", tmp_path / "out")


def _stroke(n: int = 5, scale: float = 100.0, t0: float = 1_413_213_634_544.0) -> list[dict[str, object]]:
    return [
        {"x": scale * np.cos(k), "y": scale * np.sin(k), "w": None, "z": 3.0 * k, "t": t0 + 17 * k, "stroke_id": 0}
        for k in range(n)
    ]


def _json(path: Path, data: object) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data), encoding="utf-8")
    return path


def test_midair_json_projects_onto_xy_with_image_y(tmp_path: Path) -> None:
    strokes = _stroke()
    for user, name in ((3, "square-braket-left"), (4, "square-bracket-left")):
        _json(tmp_path / f"src/u0{user}/squarebraketleft1.json", {"name": name, "subject": user, "strokes": strokes})
    summary = import_midair_json(tmp_path / "src", tmp_path / "out")
    assert summary.users == ("u03", "u04")
    assert summary.gestures == ("squarebraketleft",)
    free = read_csv(tmp_path / "out/u03/squarebraketleft/squarebraketleft1.csv").track(FREE_MARKER)
    assert np.allclose(free[:, 0], 0.017 * np.arange(5))
    assert np.allclose(free[:, 1], [s["x"] for s in strokes], atol=1e-3)
    assert np.allclose(free[:, 2], [-float(s["y"]) for s in strokes], atol=1e-3)  # type: ignore[arg-type]


def test_midair_metres_seconds_shrec_paths_and_names(tmp_path: Path) -> None:
    metres = _stroke(scale=0.05, t0=0.0)
    for s in metres:
        s["t"] = float(s["t"]) / 1000.0  # type: ignore[arg-type]
    _json(tmp_path / "src/U1/a.json", {"name": "Circle", "subject": "1", "paths": {"Palm": {"strokes": metres}}})
    _json(tmp_path / "src/Domain1/Subject7/5-1-8.json", {"name": "5", "subject": "7", "strokes": _stroke(t0=6)})
    import_midair_json(tmp_path / "src", tmp_path / "out")
    free = read_csv(tmp_path / "out/u01/circle/a.csv").track(FREE_MARKER)
    assert np.allclose(free[:, 0], 0.017 * np.arange(5))
    assert np.allclose(free[:, 1], [1000 * float(s["x"]) for s in metres], atol=1e-3)  # type: ignore[arg-type]
    assert (tmp_path / "out/u07/5/5-1-8.csv").is_file()


def test_midair_tar_xz_equals_folder_and_cleans_up(tmp_path: Path) -> None:
    _json(tmp_path / "src/3DTCGS/u02/caret1.json", {"name": "caret", "subject": 2, "strokes": _stroke()})
    _json(tmp_path / "src/3DTCGS/u02/v1.json", {"name": "v", "subject": 2, "strokes": _stroke(7)})
    archive = tmp_path / "3DTCGS.tar.xz"
    with tarfile.open(archive, "w:xz") as tar:
        tar.add(tmp_path / "src/3DTCGS", arcname="3DTCGS")
    import_midair_json(tmp_path / "src", tmp_path / "a")
    import_midair_json(archive, tmp_path / "b")
    files = sorted(p.relative_to(tmp_path / "a") for p in (tmp_path / "a").rglob("*.csv"))
    assert files == sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*.csv"))
    assert all((tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes() for f in files)


def test_midair_errors_name_the_file_and_the_archive_member(tmp_path: Path) -> None:
    bad = _json(tmp_path / "src/u02/x1.json", {"name": "x", "strokes": [{"x": 1, "y": 2, "z": 0}]})
    with pytest.raises(DataFileError, match=r"x1\.json.*no 't'"):
        import_midair_json(bad, tmp_path / "out")
    (tmp_path / "src/u02/x1.json").write_text("{not json", encoding="utf-8")
    archive = tmp_path / "set.tar.xz"
    with tarfile.open(archive, "w:xz") as tar:
        tar.add(tmp_path / "src", arcname="set")
    with pytest.raises(DataFileError, match=r"set\.tar\.xz\[set/u02/x1\.json\].*not valid JSON"):
        import_midair_json(archive, tmp_path / "out")
    _json(tmp_path / "c/u02/x1.json", {"name": "x"})
    with pytest.raises(DataFileError, match="no 'strokes'"):
        import_midair_json(tmp_path / "c", tmp_path / "out")


def test_a_broken_archive_is_a_data_error(tmp_path: Path) -> None:
    broken = tmp_path / "set.tar.xz"
    broken.write_bytes(b"not an archive at all")
    with pytest.raises(DataFileError, match=r"set\.tar\.xz.*tar archive"):
        import_midair_json(broken, tmp_path / "out")


def test_unordered_time_stamps_are_repaired_and_reported(tmp_path: Path) -> None:
    strokes = _stroke(6)
    strokes[3]["t"] = strokes[1]["t"]
    _json(tmp_path / "src/u02/v1.json", {"name": "v", "subject": 2, "strokes": strokes})
    summary = import_midair_json(tmp_path / "src", tmp_path / "out")
    assert len(summary.repaired) == 1 and "v1.json" in summary.repaired[0]
    free = read_csv(tmp_path / "out/u02/v/v1.csv").track(FREE_MARKER)
    assert len(free) == 5 and np.all(np.diff(free[:, 0]) > 0)


def test_real_dollar_logs(datasets: Path, tmp_path: Path) -> None:
    folder = datasets / "dollar1-unistroke/xml_logs/s02/medium"
    files = sorted(folder.glob("*.xml"))[::40][:4]
    for f in files:
        import_dollar_xml(f, tmp_path)
    samples = list(iter_dataset(tmp_path))
    assert {s.user for s in samples} == {"s02-medium"}
    assert len(samples) == len(files)
    for f in files:
        root = ET.fromstring(f.read_bytes())
        gesture = root.attrib["Name"].rstrip("0123456789")
        obs = read_csv(tmp_path / "s02-medium" / gesture / f"{root.attrib['Name'][len(gesture):]}.csv")
        free = obs.track(FREE_MARKER)
        assert len(free) == int(root.attrib["NumPts"])
        assert free[-1, 0] == pytest.approx(int(root.attrib["Millseconds"]) / 1000.0, abs=0.0015)


@pytest.mark.slow
def test_real_midair_archive(datasets: Path, tmp_path: Path) -> None:
    summary = import_midair_json(datasets / "midair-3d-trajectories/3DTCGS.tar.xz", tmp_path)
    assert len(summary.users) == 13
    assert len(summary.gestures) == 26  # the inconsistent 'name' fields do not split classes
    assert {"triangle", "rectangle", "caret", "v", "squarebraketleft", "squarebraketright"} <= set(summary.gestures)
    obs = read_csv(tmp_path / "u03/caret/caret1.csv")
    assert obs.markers == [ORIGIN_MARKER, FREE_MARKER]
    assert 0.3 < obs.duration < 10.0
