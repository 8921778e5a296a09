"""Printable cards: a vector PDF of the paper's size, the markers decodable, ESTOP unmistakable."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from robochat.cli import main
from robochat.errors import InputError
from robochat.vision.deck import parse_deck
from robochat.vision.markers import MarkerDetector
from robochat.vision.printing import PAPERS, card_image, card_layout, print_deck

# A small deck keeps the tests quick: five token cards and the two gesture cards.
DECK_TOML = """
[deck]
name = "test"
[gesture]
origin = 50
free = 51
[cards]
4 = "4"
11 = "REPEAT"
30 = "EXECUTE"
34 = "ESTOP"
35 = "RESUME"
"""


@pytest.fixture(scope="module")
def deck():  # type: ignore[no-untyped-def]
    return parse_deck(DECK_TOML, path="test.toml")


def _mediaboxes(pdf: bytes) -> list[tuple[float, float]]:
    boxes = re.findall(rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]", pdf)
    return [(float(w), float(h)) for w, h in boxes]


@pytest.mark.slow
@pytest.mark.parametrize(("paper", "card_mm", "per_page"), [("a4", 70.0, 4), ("letter", 50.0, 6)])
def test_the_pdf_is_vector_and_of_the_papers_size(tmp_path: Path, deck, paper: str, card_mm: float,
                                                  per_page: int) -> None:  # fmt: skip
    out = tmp_path / "cards.pdf"
    assert print_deck(deck, out, paper=paper, card_mm=card_mm) == [out]
    pdf = out.read_bytes()
    assert pdf.startswith(b"%PDF")
    # Vector: no raster image XObject anywhere (the old pages were one 200 dpi image each).
    assert not re.search(rb"/Subtype\s*/Image", pdf)
    boxes = _mediaboxes(pdf)
    assert len(boxes) == -(-7 // per_page)
    w_mm, h_mm = PAPERS[paper]
    for w, h in boxes:  # PDF units are points, 72 to the inch
        assert w == pytest.approx(w_mm / 25.4 * 72, abs=0.05) and h == pytest.approx(h_mm / 25.4 * 72, abs=0.05)
    assert card_layout(paper, card_mm).per_page == per_page


@pytest.mark.skipif(shutil.which("pdftoppm") is None, reason="pdftoppm (poppler-utils) is not installed")
def test_every_marker_decodes_from_the_rasterised_pdf_at_its_printed_size(tmp_path: Path, deck) -> None:
    out = tmp_path / "cards.pdf"
    print_deck(deck, out, card_mm=60)
    dpi = 50
    subprocess.run(["pdftoppm", "-r", str(dpi), "-png", str(out), str(tmp_path / "page")], check=True, timeout=60)
    found: dict[int, float] = {}
    det = MarkerDetector()
    for page in sorted(tmp_path.glob("page-*.png")):
        for m in det.detect(cv2.imread(str(page))).markers:
            found[m.id] = m.side
    assert set(found) == set(deck.cards) | {deck.origin, deck.free}
    # 60 mm on paper is 60 / 25.4 inches: the marker is printed at the size asked for.
    for side in found.values():
        assert side == pytest.approx(60 / 25.4 * dpi, rel=0.03)


def _red(img: np.ndarray) -> np.ndarray:
    rgb = np.asarray(img).astype(int)
    return (rgb[..., 0] > 180) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)


@pytest.mark.slow
def test_the_estop_card_has_a_red_border_and_a_striped_band_and_no_other_card_has_red(deck) -> None:
    estop = np.asarray(card_image(34, "ESTOP", deck))
    red = _red(estop)
    h, w = red.shape
    # A red frame all round the card, beyond the marker's white quiet zone.
    for edge in (red[2, :], red[-3, :], red[:, 2], red[:, -3]):
        assert edge.mean() > 0.95
    # The label band: red, crossed by white stripes (alternating along a row at both ends).
    rows = np.flatnonzero(red[:, w // 2 - 2 : w // 2 + 2].all(axis=1) & (np.arange(h) > h // 2))
    assert len(rows) > 0.1 * h
    row = red[int(np.median(rows)), : w // 5]
    assert np.count_nonzero(np.diff(row.astype(int))) >= 4
    # The marker itself is still black on white, and still decodes.
    assert MarkerDetector().detect(cv2.resize(estop[..., ::-1], None, fx=0.3, fy=0.3)).ids == {34}
    for marker, label in [(50, "ORIGIN"), (51, "FREE")] + sorted(deck.cards.items()):
        if label != "ESTOP":
            assert not _red(np.asarray(card_image(marker, label, deck))).any(), label


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--card-mm", "200"], "does not fit on a4 paper"),
        (["--paper", "letter", "--card-mm", "150"], "at most --card-mm"),
        (["--card-mm", "5"], "at least 20 mm"),
        (["--card-mm", "nan"], "at least 20 mm"),
        (["--paper", "legal"], "invalid choice"),
    ],
)
def test_a_card_that_does_not_fit_the_page_is_a_usage_error(tmp_path: Path, capsys, args, message) -> None:
    assert main(["cards", "--out", str(tmp_path / "c.pdf"), *args]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "c.pdf").exists()


def test_the_largest_card_that_fits_is_accepted_and_one_more_mm_is_not() -> None:
    for paper in PAPERS:
        with pytest.raises(InputError, match=r"at most --card-mm (\d+)") as exc:
            card_layout(paper, 1000)
        most = int(re.search(r"at most --card-mm (\d+)", str(exc.value)).group(1))  # type: ignore[union-attr]
        assert card_layout(paper, most).per_page == 1
        with pytest.raises(InputError):
            card_layout(paper, most + 1)


@pytest.mark.slow
def test_the_cli_prints_the_layout(tmp_path: Path, capsys) -> None:
    assert main(["cards", "--out", str(tmp_path / "c.pdf"), "--paper", "LETTER", "--card-mm", "50"]) == 0
    out = capsys.readouterr().out
    assert "50 mm markers, 6 to a letter page" in out
