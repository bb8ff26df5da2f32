"""The third-hand demo (``python demos/third_hand.py``): scene loop, hand-arm controller, report.

``ThirdHand(DemoOptions(...)).run(publish=...)`` replays a recording through the foot
pipeline while ``HandArm`` controllers move the two hand arms; ``cli.main`` is the command line.
See docs/demo.md.
"""

from .hand_arm import HandArm
from .third_hand import DemoOptions, ThirdHand

__all__ = ["DemoOptions", "HandArm", "ThirdHand"]
