"""footteleop: a 4-DOF force-sensing foot interface as a surgeon's third hand.

Data flow (one folder per stage):
input -> signal -> mapping -> command -> trajectory -> ik -> robot / viewer.
"""

__version__ = "0.1.0"
