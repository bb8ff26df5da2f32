"""``python -m footteleop.demo``: the third-hand demo without the clone's demos/ script
(same options as ``python demos/third_hand.py``, e.g. ``--no-viewer --speed 0 --duration 2``)."""

import sys

from .cli import main

sys.exit(main())
