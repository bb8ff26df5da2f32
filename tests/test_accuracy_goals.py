"""The tracking goals of issue 11 (bench/goals.py accuracy_goals) judge the figures they name and
can fail; reach.merge joins sample sets by counts, not by averaging fractions."""

import copy

import numpy as np

from footteleop.bench.goals import accuracy_goals
from footteleop.ik import reach

T = {"reachable": {"command_tracking_error_smoothed_mm": {"p50": 0.0, "p99": 0.0009, "max": 1.39}},
     "roll_error_deg": {"p99": 0.0015, "max": 29.0}, "saturated_fraction": 0.0007,
     "mapping_shifts": 0, "rcm_error_mm": {"median": 0.0, "p99": 0.001, "max": 0.0073},
     "joint_limit_violations": 0, "velocity_limit_violations": 0,
     "min_clearance_mm": {"arm_arm": 40.0, "arm_environment": 11.3},
     "rcm_reachable_fraction": 0.99995}


def _met(t):
    return {g["goal"]: g["met"] for g in accuracy_goals(t)}


def test_all_met_and_each_goal_can_fail():
    assert all(_met(T).values()) and len(_met(T)) == 9
    breaks = {"command_max": ("reachable", "command_tracking_error_smoothed_mm", "max", 2.01),
              "command_p99": ("reachable", "command_tracking_error_smoothed_mm", "p99", 1.2),
              "roll_p99": ("roll_error_deg", "p99", 2.5), "rcm_max": ("rcm_error_mm", "max", 0.6),
              "clearance": ("min_clearance_mm", "arm_environment", 4.9),
              "saturated": ("saturated_fraction", 0.011), "mapping_shifts": ("mapping_shifts", 1),
              "limit_violations": ("velocity_limit_violations", 3),
              "box_reachable": ("rcm_reachable_fraction", 0.9985)}
    for name, path in breaks.items():
        t = copy.deepcopy(T)
        d = t
        for k in path[:-2]:
            d = d[k]
        d[path[-2]] = path[-1]
        met = _met(t)
        assert met[name] is False and sum(v is False for v in met.values()) == 1, name


def test_a_missing_figure_is_not_met_but_unknown():
    t = copy.deepcopy(T)
    del t["rcm_reachable_fraction"], t["min_clearance_mm"]["arm_arm"]
    met = _met(t)
    assert met["box_reachable"] is None and met["clearance"] is None


def test_merge_counts_samples():
    a = {"fraction": 1.0, "n": 100, "projected": 3, "misses": [], "miss_tip_error_mm": [],
         "miss_roll_error_deg": [], "box": [[0, 1]] * 4}
    b = {"fraction": 0.98, "n": 50, "projected": 1, "misses": [[0.1] * 4], "miss_tip_error_mm": [2.0],
         "miss_roll_error_deg": [0.5], "box": [[0, 1]] * 4}
    m = reach.merge([a, b])
    assert m["n"] == 150 and m["projected"] == 4 and len(m["misses"]) == 1
    assert np.isclose(m["fraction"], 149 / 150) and m["fractions"] == [1.0, 0.98]
