import os
import sys

# `python -m robochat` puts the current folder first on sys.path; a `matplotlib.py` (or any
# module) lying next to the user's files must not shadow the real one, so drop that entry.
# robochat itself is already imported, and --backend names a user's file by its path.
if sys.path and sys.path[0] in ("", os.getcwd()):
    del sys.path[0]

from robochat.cli import main  # noqa: E402

sys.exit(main())
