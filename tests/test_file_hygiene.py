"""Files a user would miss: never overwritten by an output, written atomically, read only when
they are regular files of a sane size, their numbers parsed strictly (issue 22)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robochat.cli import main
from robochat.errors import DataFileError, SourceError
from robochat.fileio import atomic_write, read_text, strict_float, write_text_atomic
from robochat.gestures import read_csv
from robochat.live.journal import read_journal

ROOT = Path(__file__).resolve().parents[1]
SAMPLE = "t,marker,x,y\n0.000000,1,10.0,10.0\n0.033333,1,20.0,12.0\n0.066666,1,30.0,15.0\n"


def _dataset(root: Path) -> Path:
    f = root / "diver" / "circle" / "01.csv"
    f.parent.mkdir(parents=True)
    f.write_text(SAMPLE)
    return f


@pytest.mark.parametrize("command", ["train", "enrol"])
def test_gestures_out_never_overwrites_an_input_sample(command: str, tmp_path: Path, capsys) -> None:
    sample = _dataset(tmp_path / "data")
    folder = tmp_path / "data" if command == "train" else tmp_path / "data" / "diver"
    assert main(["gestures", command, str(folder), "--out", str(sample)]) == 2
    assert "would be overwritten" in capsys.readouterr().err
    assert sample.read_text() == SAMPLE  # before: the diver's sample became a database


def test_gestures_import_out_is_not_its_source(tmp_path: Path, capsys) -> None:
    src = tmp_path / "logs"
    src.mkdir()
    (src / "s01.xml").write_text("<Gesture/>")
    assert main(["gestures", "import", "dollar-xml", str(src), str(src)]) == 2
    assert "would be overwritten" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["fifo", "zero"])
def test_a_sample_that_is_a_fifo_or_dev_zero_is_refused_not_read(kind: str, tmp_path: Path) -> None:
    sample = _dataset(tmp_path / "data")
    sample.unlink()
    if kind == "fifo":
        os.mkfifo(sample)
    else:
        sample.symlink_to("/dev/zero")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.run([sys.executable, "-m", "robochat", "gestures", "train", str(tmp_path / "data"),
                           "--out", str(tmp_path / "db.json")], capture_output=True, text=True, timeout=120,
                          env=env)  # fmt: skip  # before: hung for ever
    assert proc.returncode == 2, proc.stderr
    assert "not a regular file" in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("out", ["folder", "/dev/full"])
def test_an_out_that_cannot_take_the_file_is_a_clear_error(out: str, tmp_path: Path, capsys) -> None:
    if out == "/dev/full" and not Path(out).exists():
        pytest.skip("no /dev/full here")
    from robochat.gestures.sim.simulate import generate_dataset

    generate_dataset(tmp_path / "data", users=1, samples_per_gesture=1, noise_per_user=0, seed=3)
    target = str(tmp_path) if out == "folder" else out
    assert main(["gestures", "train", str(tmp_path / "data"), "--out", target]) == 2
    err = capsys.readouterr().err
    assert target in err and ("is a folder" in err or "No space left" in err) and "Traceback" not in err


def test_numbers_are_parsed_strictly(tmp_path: Path) -> None:
    f = tmp_path / "s.csv"
    f.write_text("t,marker,x,y\n0,1,10,10\n0_033333,1,20,12\n")
    with pytest.raises(DataFileError, match=r"s\.csv:3: cannot read"):
        read_csv(f)  # before: t = 33333
    for bad in ("1_000", "inf", "nan", "0x10", "١", "", "1e", "--1"):
        with pytest.raises(ValueError):
            strict_float(bad)
    assert [strict_float(s) for s in ("1", "-1.5", " 2e-3 ", ".5", "+3.")] == [1.0, -1.5, 0.002, 0.5, 3.0]


def test_atomic_writes_keep_the_old_file_on_failure(tmp_path: Path) -> None:
    p = tmp_path / "db.json"
    write_text_atomic(p, "old\n")
    with pytest.raises(RuntimeError), atomic_write(p) as f:
        f.write("half of the new")
        raise RuntimeError("Ctrl-C, a full disk")
    assert p.read_text() == "old\n" and sorted(x.name for x in tmp_path.iterdir()) == ["db.json"]
    with pytest.raises(SourceError, match="does not exist"):
        write_text_atomic(tmp_path / "missing" / "x.json", "x")
    with pytest.raises(SourceError, match="is a folder"):
        write_text_atomic(tmp_path, "x")


def test_reading_refuses_folders_and_oversized_files(tmp_path: Path) -> None:
    with pytest.raises(SourceError, match="is a folder"):
        read_text(tmp_path, "the program")
    big = tmp_path / "big.rc"
    big.write_text("x" * 100)
    with pytest.raises(DataFileError, match="more than the limit of 10 bytes"):
        read_text(big, "the program", limit=10)


def _journal(tmp_path: Path, times: list[float]) -> Path:
    records = [{"type": "session", "version": 1, "source": "test"}]
    records += [{"type": "card", "t": t, "token": "0", "marker": -1, "since": 0.0} for t in times]
    p = tmp_path / "j.jsonl"
    p.write_text("".join(json.dumps(r) + "\n" for r in records))
    return p


def test_journal_times_must_not_go_back_nor_be_absurd(tmp_path: Path, capsys) -> None:
    with pytest.raises(DataFileError, match=r"j\.jsonl:3: .*t=1 s goes back in time.*t=100 s"):
        read_journal(_journal(tmp_path, [100.0, 1.0]))
    with pytest.raises(DataFileError, match=r"j\.jsonl:2: .*0\.\.1e\+07"):
        read_journal(_journal(tmp_path, [1e308]))
    assert len(read_journal(_journal(tmp_path, [1.0, 1.0, 2.0]))) == 4  # equal times are fine
    assert main(["replay", str(_journal(tmp_path, [100.0, 1.0]))]) == 1  # before: ran, e-stop applied late
    assert "goes back in time" in capsys.readouterr().err
