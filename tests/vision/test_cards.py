"""The card debouncer: one token per deliberate showing, ESTOP at once."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from robochat.vision.cards import CardDebouncer

FPS = 15.0
CARDS = {4: "4", 7: "REPEAT", 34: "ESTOP"}


def run(frames: list[set[int]], **kw) -> list[tuple[float, str]]:
    deb = CardDebouncer(CARDS, frame_interval=1 / FPS, **kw)
    out = []
    for i, ids in enumerate(frames):
        out += [(e.t, e.token) for e in deb.update(i / FPS, ids)]
    return out


# A showing: (frames in view, frames of drop-outs inside it at most 2 long, frames away after it).
showing = st.tuples(
    st.one_of(st.integers(1, 3), st.integers(6, 25)),  # clearly short (< 0.2 s) or clearly long (> 0.3 s)
    st.lists(st.integers(1, 2), max_size=2),
    st.integers(5, 12),  # away for > 0.25 s: the card has left the view
)


@pytest.mark.slow
@given(st.lists(showing, min_size=1, max_size=8))
def test_one_token_per_sufficiently_long_showing(showings) -> None:
    frames: list[set[int]] = [set()]
    expected = 0
    for on, dropouts, off in showings:
        seen: list[set[int]] = [{4}] * on
        if on >= 6:
            expected += 1
            for k, d in enumerate(dropouts):  # brief detection drop-outs, 2 frames apart, do not end it
                at = 2 + k * (d + 2)
                seen[at:at] = [set()] * d
        frames += seen + [set()] * off
    tokens = run(frames)
    assert [tok for _, tok in tokens] == ["4"] * expected


@given(st.integers(6, 30), st.integers(0, 20))
def test_a_card_held_long_counts_once_at_the_hold_time(on: int, lead: int) -> None:
    frames = [set()] * lead + [{7}] * on + [set()] * 3
    tokens = run(frames, hold=0.3)
    assert len(tokens) == 1
    t, tok = tokens[0]
    assert tok == "REPEAT" and abs(t - (lead / FPS + 0.3)) <= 0.5 / FPS + 1e-9


def test_showing_four_twice_gives_four_four() -> None:
    frames = [{4}] * 10 + [set()] * 6 + [{4}] * 10
    assert [tok for _, tok in run(frames)] == ["4", "4"]
    # Kept in view with only a brief drop-out, it is still one showing.
    assert [tok for _, tok in run([{4}] * 10 + [set()] * 2 + [{4}] * 10)] == ["4"]


def test_estop_fires_on_its_first_frame() -> None:
    frames = [set(), {4}, {4, 34}, {4, 34}, {34}]
    assert run(frames) == [(2 / FPS, "ESTOP")]


def test_two_cards_in_view_count_independently() -> None:
    frames = [{4}] * 3 + [{4, 7}] * 8 + [{7}] * 3
    assert sorted(tok for _, tok in run(frames)) == ["4", "REPEAT"]


def test_unknown_markers_are_ignored() -> None:
    assert run([{99}] * 20) == []


def test_a_card_held_through_a_stall_of_the_stream_counts_once() -> None:
    # A live stream stalls (or frames are dropped because processing fell behind): no frame
    # shows the view without the card, so the showing goes on and is not counted again.
    d = CardDebouncer({4: "4"}, hold=0.3, release=0.25, frame_interval=1 / 15)
    counted = [c.token for t in (0.0, 0.1, 0.2, 0.3, 0.4) for c in d.update(t, [4])]
    assert counted == ["4"]
    assert d.update(1.5, [4]) == [] and d.update(1.6, [4]) == []  # after 1.1 s without frames
    # Frames without it for more than `release`: the showing ends, the next one counts.
    assert d.update(1.7, []) == [] and d.update(1.9, []) == [] and d.update(2.0, []) == []
    assert [c.token for t in (2.1, 2.2, 2.3, 2.4) for c in d.update(t, [4])] == ["4"]
