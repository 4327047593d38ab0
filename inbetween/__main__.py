"""``python -m inbetween`` is the ``inbetween`` command."""

import sys

from inbetween.cli import main

sys.exit(main())
