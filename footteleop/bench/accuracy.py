"""``footteleop bench accuracy``: direction identification, RCM / tip tracking, joint limits.

- Direction identification accuracy (paper section VI: correct samples / samples with any
  non-zero DOF) per mapping method per data set, mean +- sd over the cohort (as ``reproduce``),
  beside the paper's figures (kinematic -> ICA, table in ../shared/PAPER-NOTES.md).
- RCM error (distance of the trocar point to the tool axis, m) and tip tracking error (tool tip
  to commanded tip, m) over every subject's replay through the live Pipeline.
- Joint-limit violations over those replays (count of samples with any joint beyond its limit).

The cohort is synthetic (footteleop/data/subjects, see docs/subjects.md): the comparison with the
paper is of method, not of people.
"""

from __future__ import annotations

#: Paper, section VI: mean +- sd (%) over 10 subjects, by data set.
PAPER_ACCURACY = {
    "kinematic": {"1": (68.0, 16.0), "2": (63.0, 19.0), "3": (57.0, 13.0)},
    "ica": {"1": (88.0, 6.0), "2": (79.0, 12.0), "3": (72.0, 10.0)},
}

from .models import Unavailable  # noqa: E402


def direction_accuracy(quick: bool) -> dict:
    raise Unavailable("footteleop reproduce machinery not available")


def tracking(quick: bool) -> dict:
    raise Unavailable("footteleop.teleop not available")
