"""Third-hand demo: python demos/third_hand.py --replay subject09.csv (see docs/demo.md).

A recorded subject's foot drives the third (foot) arm through the full footteleop pipeline
while the two hand-controlled arms run a scripted suturing-like task, shown in Meshcat.
The logic lives in footteleop.demo (tested); this script is only the entry point.
"""

import sys

from footteleop.demo.cli import main

if __name__ == "__main__":
    sys.exit(main())
