"""The vision front end: frames from a video, image folder or camera -> markers -> cards and gestures.

    from robochat.vision import FrontEnd, MarkerDetector, default_deck, open_source

* :class:`MarkerDetector`: the only code that calls ``cv2.aruco``; :class:`TrackingDetector`
  follows the cards between full searches (what ``watch`` runs by default).
* :func:`load_deck` / :func:`default_deck`: which card is which token.
* :class:`FrontEnd`: the frame loop's vision half; each frame releases time-ordered counted
  cards and captured gestures' observations (recognising them is the live layer's).
* :class:`Script`, :func:`render_video`: rendered diver scenes for tests and demos.
* :func:`print_deck`: printable cards.

A whole dive (watch, replay, journal, demo) is the live layer's: :mod:`robochat.live`.

May import: :mod:`robochat.gestures` (``Observation``; the simulator for rendered scenes),
:mod:`robochat.language` (the profile, to check a deck's tokens) and the shared root modules;
never the interpreter, the backends or the live layer, and nothing here calls into them: vision
hands over what it saw, and recognising a gesture is the live layer's.
"""

from robochat.vision.deck import Deck, default_deck, load_deck, parse_deck
from robochat.vision.frontend import FrameInfo, FrontEnd, Released
from robochat.vision.markers import Detections, Detector, Marker, MarkerDetector
from robochat.vision.printing import print_deck
from robochat.vision.render import SceneRenderer, Script, Water, render_video
from robochat.vision.streams import open_source
from robochat.vision.tracking import TrackingDetector

__all__ = [
    "Deck",
    "Detections",
    "Detector",
    "FrameInfo",
    "FrontEnd",
    "Marker",
    "MarkerDetector",
    "Released",
    "SceneRenderer",
    "Script",
    "TrackingDetector",
    "Water",
    "default_deck",
    "load_deck",
    "open_source",
    "parse_deck",
    "print_deck",
    "render_video",
]
