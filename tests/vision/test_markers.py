"""The marker adapter: real photographs, dictionaries by name, OpenCV 4/5 id shapes, quiet zones."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from robochat.errors import InputError
from robochat.vision.markers import MarkerDetector, _as_ids, marker_image

# From ../shared/datasets/marker-images/README.md
SWAT = {
    "swat_IMG_0612.jpg": {3},
    "swat_IMG_0615.jpg": {2},
    "swat_clipboard00.png": set(range(20)),
}


@pytest.mark.parametrize("mode", ["fast", "classic"])
@pytest.mark.parametrize("name", sorted(SWAT))
def test_real_photographs_give_the_listed_ids_and_nothing_else(datasets, name: str, mode: str) -> None:
    image = cv2.imread(str(datasets / "marker-images" / name))
    assert image is not None
    found = MarkerDetector(mode=mode).detect(image, t=1.5)  # type: ignore[arg-type]
    assert found.ids == SWAT[name]
    for m in found.markers:
        assert m.t == 1.5 and m.corners.shape == (4, 2) and m.side > 5
        assert m.corners[:, 0].min() <= m.centre[0] <= m.corners[:, 0].max()


def test_other_dictionary_by_name_on_a_real_photograph(datasets) -> None:
    image = cv2.imread(str(datasets / "marker-images" / "ocvc_singlemarkersoriginal.jpg"))
    assert MarkerDetector("DICT_6X6_250").detect(image).ids == {23, 40, 62, 98, 124, 203}


def _card_on_grey(marker: int, side: int, quiet: float = 0.25, frame=(720, 1280)) -> np.ndarray:
    img = np.full(frame, 110, np.uint8)
    q = int(side * quiet)
    card = np.full((side + 2 * q, side + 2 * q), 235, np.uint8)
    card[q : q + side, q : q + side] = marker_image(marker, side)
    img[5 : 5 + side + 2 * q, 20 : 20 + side + 2 * q] = card
    return img


@pytest.mark.parametrize("quiet", [0.125, 0.25])  # one marker cell of white, or two
@pytest.mark.parametrize("side", [30, 60, 120, 240, 400])
def test_markers_with_a_visible_quiet_zone_are_found_at_any_size(side: int, quiet: float) -> None:
    # OpenCV 5's default minMarkerDistanceRate loses all of these to the quiet zone's outline.
    det = MarkerDetector().detect(_card_on_grey(7, side, quiet))
    assert det.ids == {7}
    assert det.get(7).side == pytest.approx(side, rel=0.05)


def test_ids_of_opencv_4_and_5_shapes() -> None:
    assert _as_ids(None).shape == (0,)
    assert list(_as_ids(np.array([[3], [5]]))) == [3, 5]
    assert list(_as_ids(np.array([3, 5]))) == [3, 5]
    assert _as_ids(np.zeros(0)).shape == (0,)


def test_empty_and_blank_frames_give_no_markers() -> None:
    d = MarkerDetector()
    assert not d.detect(np.zeros((0, 0), np.uint8))
    assert not d.detect(np.full((240, 320, 3), 128, np.uint8))


def test_unknown_dictionary_and_mode_are_input_errors() -> None:
    with pytest.raises(InputError, match="DICT_APRILTAG_36h11"):
        MarkerDetector("DICT_NOPE")
    with pytest.raises(InputError, match="classic"):
        MarkerDetector(mode="quick")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="outside"):
        marker_image(5000, 64)
