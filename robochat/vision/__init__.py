"""The vision front end: fiducial cards and gestures from a video, image folder or camera.

    from robochat.vision import watch
    result = watch("dive.mp4", journal="dive.jsonl", on_event=lambda e: print(e.describe()))

* :func:`watch` / :func:`replay`: a whole session from a source, or again from its journal.
* :class:`MarkerDetector`: the only code that calls ``cv2.aruco``.
* :func:`load_deck` / :func:`default_deck`: which card is which token.
* :class:`FrontEnd`, :class:`TokenStream`: the frame loop and the time-ordered token stream.
* :class:`Script`, :func:`render_video`: rendered diver scenes for tests and demos.
* :func:`print_deck`: printable cards. :func:`run_demo`: ``robochat demo``.
"""

from robochat.vision.deck import Deck, default_deck, load_deck, parse_deck
from robochat.vision.demo import FIG1, run_demo
from robochat.vision.frontend import FrontEnd
from robochat.vision.journal import Journal, read_journal
from robochat.vision.markers import Detections, Marker, MarkerDetector
from robochat.vision.printing import print_deck
from robochat.vision.render import SceneRenderer, Script, Water, render_video
from robochat.vision.sources import open_source
from robochat.vision.stream import TokenStream
from robochat.vision.watch import SessionResult, replay, watch

__all__ = [
    "FIG1",
    "Deck",
    "Detections",
    "FrontEnd",
    "Journal",
    "Marker",
    "MarkerDetector",
    "SceneRenderer",
    "Script",
    "SessionResult",
    "TokenStream",
    "Water",
    "default_deck",
    "load_deck",
    "open_source",
    "parse_deck",
    "print_deck",
    "read_journal",
    "render_video",
    "replay",
    "run_demo",
    "watch",
]
