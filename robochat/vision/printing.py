"""Printable card decks: one card per token, with its marker, quiet zone and a large label.

``robochat cards --out cards.pdf`` lays the deck out on A4 pages (2 x 2 cards of about
95 x 130 mm), with thin cut lines. Each card holds the marker (70 mm), a white quiet zone
around it (the detector needs it), the token in large letters below and, in small print,
the marker id and dictionary. Laminate the cards for diving. Output is a multi-page PDF, or
PNG pages (``cards.png`` gives ``cards-1.png``, ``cards-2.png`` ...).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from robochat.errors import InputError, SourceError
from robochat.vision.deck import Deck
from robochat.vision.markers import marker_image

__all__ = ["card_image", "print_deck"]

DPI = 200
_MM = DPI / 25.4
_A4 = (int(210 * _MM), int(297 * _MM))
_CARD = (int(95 * _MM), int(130 * _MM))
_MARKER = int(70 * _MM)


def _font(size: int, bold: bool = True) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    names = ["DejaVuSans-Bold.ttf", "DejaVuSans.ttf"] if bold else ["DejaVuSans.ttf"]
    for name in names:
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            pass
        try:
            import matplotlib

            return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / name), size)
        except (ImportError, OSError):
            pass
    return ImageFont.load_default(size=size)


def _fit(draw: ImageDraw.ImageDraw, text: str, width: int, size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """The largest font (up to ``size``) in which ``text`` fits ``width`` pixels."""
    font = _font(size)
    while size > 12:
        left, _, right, _ = draw.textbbox((0, 0), text, font=font)
        if right - left <= width:
            return font
        size = int(size * 0.9)
        font = _font(size)
    return font


def card_image(marker: int, label: str, deck: Deck, note: str = "") -> Image.Image:
    """One card (RGB, 95 x 130 mm at 200 dpi): marker, quiet zone, label, small print."""
    card = Image.new("RGB", _CARD, "white")
    draw = ImageDraw.Draw(card)
    m = marker_image(marker, _MARKER, deck.dictionary)
    x0 = (_CARD[0] - _MARKER) // 2
    y0 = int(12 * _MM)  # 12 mm of white above and at least as much at the sides: the quiet zone
    card.paste(Image.fromarray(np.asarray(m)).convert("RGB"), (x0, y0))
    top = y0 + _MARKER + int(9 * _MM)  # a full marker cell of white below, then the label
    font = _fit(draw, label, _CARD[0] - int(12 * _MM), int(22 * _MM))
    left, t, right, b = draw.textbbox((0, 0), label, font=font)
    draw.text(((_CARD[0] - (right - left)) // 2 - left, top - t), label, fill="black", font=font)
    small = _font(int(2.8 * _MM), bold=False)
    info = f"id {marker} · {deck.dictionary}" + (f" · {note}" if note else "")
    draw.text((int(4 * _MM), _CARD[1] - int(6 * _MM)), info, fill=(90, 90, 90), font=small)
    draw.rectangle([0, 0, _CARD[0] - 1, _CARD[1] - 1], outline=(170, 170, 170), width=2)  # cut line
    return card


def _cards(deck: Deck) -> list[Image.Image]:
    out = [
        card_image(deck.origin, "ORIGIN", deck, "gesture card: hold still"),
        card_image(deck.free, "FREE", deck, "gesture card: draw with it"),
    ]
    for marker in sorted(deck.cards):
        out.append(card_image(marker, deck.cards[marker], deck))
    return out


def print_deck(deck: Deck, out: str | Path) -> list[Path]:
    """Write the deck as a PDF (one file) or PNG pages; returns the files written."""
    p = Path(out)
    suffix = p.suffix.lower()
    if suffix not in (".pdf", ".png"):
        raise InputError(f"{p}: cards are written as .pdf or .png pages, not {suffix or 'no suffix'!r}")
    cards = _cards(deck)
    cols, rows = 2, 2
    gap_x = (_A4[0] - cols * _CARD[0]) // (cols + 1)
    gap_y = (_A4[1] - rows * _CARD[1]) // (rows + 1)
    pages: list[Image.Image] = []
    for i in range(0, len(cards), cols * rows):
        page = Image.new("RGB", _A4, "white")
        for k, card in enumerate(cards[i : i + cols * rows]):
            r, c = divmod(k, cols)
            page.paste(card, (gap_x + c * (_CARD[0] + gap_x), gap_y + r * (_CARD[1] + gap_y)))
        pages.append(page)
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".pdf":
            pages[0].save(p, "PDF", resolution=DPI, save_all=True, append_images=pages[1:])
            return [p]
        files = []
        for n, page in enumerate(pages, start=1):
            f = p.with_name(f"{p.stem}-{n}{p.suffix}")
            page.save(f, dpi=(DPI, DPI))
            files.append(f)
        return files
    except OSError as exc:
        raise SourceError(f"{p}: cannot write ({exc.strerror or exc})") from exc
