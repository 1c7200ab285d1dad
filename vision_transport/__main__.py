"""``python -m vision_transport`` runs the command-line interface."""

import sys

from vision_transport.cli import main

if __name__ == "__main__":
    sys.exit(main())
