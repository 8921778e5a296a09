"""Printable card decks: one card per token, with its marker, quiet zone and a large label.

``robochat cards --out cards.pdf`` lays the deck out on pages of ``--paper a4|letter``, as
many cards to a page as fit, with thin cut lines. Each card holds the marker (``--card-mm``,
default 70 mm), a white quiet zone of more than one marker cell around it (the detector
needs it), the token in large letters below and, in small print, the marker id and
dictionary. The ESTOP card is unlike every other: a red border and a red label band with
hazard stripes, so a diver finds it without reading. Laminate the cards for diving.

The PDF is vector: every marker is one filled path of its black cells and the text is drawn
as outlines (matplotlib's PDF backend, nothing to install), so it prints crisp at any size.
``cards.png`` writes the same pages as 200 dpi PNGs instead (``cards-1.png`` ...).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robochat.errors import InputError, SourceError
from robochat.fileio import atomic_write
from robochat.vision.deck import Deck
from robochat.vision.markers import marker_cells

__all__ = ["DEFAULT_CARD_MM", "PAPERS", "CardLayout", "card_image", "card_layout", "print_deck"]

PAPERS: dict[str, tuple[float, float]] = {"a4": (210.0, 297.0), "letter": (215.9, 279.4)}
DEFAULT_CARD_MM = 70.0
PNG_DPI = 200
_MARGIN = 6.0  # mm of page edge most printers cannot print
_FOOTER = 6.0  # mm below the cards for the page's small print and scale bar
_MIN_CARD_MM = 20.0  # below this the small print is unreadable and the detection range tiny
_ESTOP_RED = "#d7141a"
_INK = "black"


@dataclass(frozen=True)
class CardLayout:
    """Where cards go on a page; every length in mm, y down from the page's top edge."""

    paper: str
    page: tuple[float, float]
    marker: float
    card: tuple[float, float]
    cols: int
    rows: int
    origins: tuple[tuple[float, float], ...]  # top-left corner of each card slot

    @property
    def per_page(self) -> int:
        return self.cols * self.rows

    @property
    def k(self) -> float:
        """The card's scale against the 70 mm design."""
        return self.marker / DEFAULT_CARD_MM


def card_layout(paper: str = "a4", card_mm: float = DEFAULT_CARD_MM) -> CardLayout:
    """The layout of cards with a ``card_mm`` marker on ``paper``; :class:`InputError` saying
    why when the paper is unknown or the card does not fit the printable page."""
    key = str(paper).lower()
    if key not in PAPERS:
        raise InputError(f"--paper {paper!r}: expected one of {', '.join(PAPERS)}")
    mm = float(card_mm)
    if not math.isfinite(mm) or mm < _MIN_CARD_MM:
        raise InputError(f"--card-mm {card_mm!r}: expected a marker side of at least {_MIN_CARD_MM:g} mm")
    pw, ph = PAPERS[key]
    k = mm / DEFAULT_CARD_MM
    cw, ch = 95.0 * k, 130.0 * k  # the 70 mm design: 95 x 130 mm with quiet zone and label
    uw, uh = pw - 2 * _MARGIN, ph - 2 * _MARGIN - _FOOTER
    if cw > uw or ch > uh:
        most = math.floor(DEFAULT_CARD_MM * min(uw / 95.0, uh / 130.0))
        raise InputError(
            f"--card-mm {mm:g}: a card of {cw:.0f} x {ch:.0f} mm does not fit on {key} paper "
            f"({uw:.0f} x {uh:.0f} mm printable); at most --card-mm {most}"
        )
    cols, rows = int(uw // cw), int(uh // ch)
    gx, gy = (uw - cols * cw) / (cols + 1), (uh - rows * ch) / (rows + 1)
    origins = tuple(
        (_MARGIN + gx + c * (cw + gx), _MARGIN + gy + r * (ch + gy)) for r in range(rows) for c in range(cols)
    )
    return CardLayout(key, (pw, ph), mm, (cw, ch), cols, rows, origins)


def _text(ax: Any, text: str, x: float, y: float, height: float, width: float, *, bold: bool, colour: str) -> None:
    """``text`` as filled outlines, centred on ``x`` with its cap top at ``y`` (mm, y down):
    ``height`` mm tall (caps), shrunk to ``width`` mm if wider."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.patches import PathPatch
    from matplotlib.textpath import TextPath
    from matplotlib.transforms import Affine2D

    prop = FontProperties(family="DejaVu Sans", weight="bold" if bold else "normal")
    path = TextPath((0, 0), text, size=100.0, prop=prop)
    # The control points bound the outline: close enough to centre it, far cheaper than the
    # exact extents of every curve.
    x0, x1 = float(path.vertices[:, 0].min()), float(path.vertices[:, 0].max())
    cap = float(TextPath((0, 0), "H", size=100.0, prop=prop).vertices[:, 1].max())
    s = height / cap
    if (x1 - x0) * s > width:
        s = width / (x1 - x0)
    # TextPath is y up from the baseline; the page is y down.
    tr = Affine2D().translate(-(x0 + x1) / 2, -cap).scale(s, -s).translate(x, y)
    _add(ax, PathPatch(tr.transform_path(path), facecolor=colour, edgecolor="none", lw=0))


def _add(ax: Any, patch: Any) -> None:
    """Add a patch without updating the data limits (they are the page, set once; updating
    them measures every curve of every letter)."""
    ax.add_artist(patch)


def _marker(ax: Any, cells: np.ndarray, x: float, y: float, side: float) -> None:
    """The marker as one path of black rectangles (a run of black cells per row)."""
    from matplotlib.patches import PathPatch
    from matplotlib.path import Path as MPath

    n = cells.shape[0]
    cell = side / n
    verts: list[tuple[float, float]] = []
    for r in range(n):
        row = np.concatenate([[False], cells[r], [False]])
        edges = np.flatnonzero(np.diff(row.astype(np.int8)))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            x0, x1, y0, y1 = x + a * cell, x + b * cell, y + r * cell, y + (r + 1) * cell
            verts += [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
    codes = [MPath.MOVETO, MPath.LINETO, MPath.LINETO, MPath.LINETO, MPath.CLOSEPOLY] * (len(verts) // 5)
    # One path, non-zero fill: neighbouring cells join without hairline seams.
    _add(ax, PathPatch(MPath(verts, codes), facecolor=_INK, edgecolor="none", lw=0))


def _draw_card(ax: Any, x: float, y: float, lay: CardLayout, marker: int, label: str, deck: Deck, note: str) -> None:
    from matplotlib.patches import Polygon, Rectangle

    k, (cw, ch), m = lay.k, lay.card, lay.marker
    estop = label == "ESTOP"
    _add(ax, Rectangle((x, y), cw, ch, facecolor="white", edgecolor="#aaaaaa", lw=0.4))  # cut line
    mx, my = x + (cw - m) / 2, y + 12.0 * k  # 12 mm of white above, 12.5 at the sides: the quiet zone
    _marker(ax, marker_cells(marker, deck.dictionary), mx, my, m)
    top = my + m + 9.0 * k  # a full marker cell of white below, then the label
    if estop:
        # A red frame outside the quiet zone, and the label white on a red hazard band.
        b = 2.5 * k
        for rx, ry, rw, rh in ((x, y, cw, b), (x, y + ch - b, cw, b), (x, y, b, ch), (x + cw - b, y, b, ch)):
            _add(ax, Rectangle((rx, ry), rw, rh, facecolor=_ESTOP_RED, edgecolor="none", lw=0))
        band_y, band_h = top - 2.5 * k, 24.0 * k
        _add(ax, Rectangle((x + b, band_y), cw - 2 * b, band_h, facecolor=_ESTOP_RED, edgecolor="none", lw=0))
        step = 5.0 * k
        for end in (x + b + 0.5 * k, x + cw - b - 16.7 * k):
            for i in range(3):  # white diagonal stripes at both ends of the band
                sx = end + i * step
                _add(ax, Polygon(
                    [(sx, band_y + band_h), (sx + 2.2 * k, band_y + band_h), (sx + 2.2 * k + 4 * k, band_y),
                     (sx + 4 * k, band_y)], closed=True, facecolor="white", edgecolor="none", lw=0,
                ))  # fmt: skip
        _text(ax, label, x + cw / 2, top + 2.0 * k, 15.0 * k, cw - 42.0 * k, bold=True, colour="white")
    else:
        _text(ax, label, x + cw / 2, top, 16.0 * k, cw - 12.0 * k, bold=True, colour=_INK)
    info = f"id {marker} · {deck.dictionary}" + (f" · {note}" if note else "")
    small = max(1.6, 2.0 * k)
    _text(ax, info, x + cw / 2, y + ch - 4.0 * k - small, small, cw - 8.0 * k, bold=False, colour="#555555")


def _cards(deck: Deck) -> list[tuple[int, str, str]]:
    out = [
        (deck.origin, "ORIGIN", "gesture card: hold still"),
        (deck.free, "FREE", "gesture card: draw with it"),
    ]
    return out + [(marker, deck.cards[marker], "") for marker in sorted(deck.cards)]


def _figure(size_mm: tuple[float, float]) -> tuple[Any, Any]:
    """A figure of ``size_mm`` with one axes in mm, y down, no frame."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(size_mm[0] / 25.4, size_mm[1] / 25.4))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(0.0, size_mm[0])
    ax.set_ylim(size_mm[1], 0.0)
    ax.set_axis_off()
    return fig, ax


def _pages(deck: Deck, lay: CardLayout) -> Iterator[Any]:
    from matplotlib.patches import Rectangle

    cards = _cards(deck)
    pages = -(-len(cards) // lay.per_page)
    for n in range(pages):
        fig, ax = _figure(lay.page)
        for (x, y), (marker, label, note) in zip(lay.origins, cards[n * lay.per_page :], strict=False):
            _draw_card(ax, x, y, lay, marker, label, deck, note)
        # A 50 mm bar to check the print scale, and what the page holds.
        pw, ph = lay.page
        fy = ph - _MARGIN - 2.0
        _add(ax, Rectangle((_MARGIN, fy - 1.0), 50.0, 1.0, facecolor=_INK, edgecolor="none", lw=0))
        foot = (
            f"50 mm: print at 100 % (no fit to page) · deck {deck.name} · {deck.dictionary} · "
            f"marker {lay.marker:g} mm · page {n + 1}/{pages}"
        )
        _text(ax, foot, (_MARGIN + 53.0 + pw - _MARGIN) / 2, fy - 2.2, 2.0, pw - 2 * _MARGIN - 56.0,
              bold=False, colour="#555555")  # fmt: skip
        yield fig


def card_image(marker: int, label: str, deck: Deck, note: str = "", card_mm: float = DEFAULT_CARD_MM) -> Any:
    """One card as a PIL RGB image at 200 dpi (what the pages hold, rasterised)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    lay = card_layout("a4", card_mm)
    fig, ax = _figure(lay.card)
    _draw_card(ax, 0.0, 0.0, lay, marker, label, deck, note)
    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(PNG_DPI)
    canvas.draw()
    return Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())


def print_deck(deck: Deck, out: str | Path, *, paper: str = "a4", card_mm: float = DEFAULT_CARD_MM) -> list[Path]:
    """Write the deck as a vector PDF (one file) or 200 dpi PNG pages; returns the files written."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.backends.backend_pdf import FigureCanvasPdf, PdfPages

    p = Path(out)
    suffix = p.suffix.lower()
    if suffix not in (".pdf", ".png"):
        raise InputError(f"{p}: cards are written as .pdf or .png pages, not {suffix or 'no suffix'!r}")
    lay = card_layout(paper, card_mm)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".pdf":
            # No creation date: the same deck gives the same file.
            # Atomic: a full disk or Ctrl-C mid-deck leaves the old PDF, not half a new one.
            with (
                atomic_write(p, binary=True) as fh,
                PdfPages(fh, metadata={"Creator": "robochat cards", "CreationDate": None}) as pdf,
            ):
                for fig in _pages(deck, lay):
                    FigureCanvasPdf(fig)
                    pdf.savefig(fig)
            return [p]
        files = []
        for n, fig in enumerate(_pages(deck, lay), start=1):
            f = p.with_name(f"{p.stem}-{n}{p.suffix}")
            FigureCanvasAgg(fig)
            with atomic_write(f, binary=True) as fh:
                fig.savefig(fh, dpi=PNG_DPI, format="png")
            files.append(f)
        return files
    except OSError as exc:
        raise SourceError(f"{p}: cannot write ({exc.strerror or exc})") from exc
