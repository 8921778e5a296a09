import sys

from robochat.cli import main

sys.exit(main())
