"""Virtual subjects v2: a seated leg and foot on the pedal, on a unit within manufacturing tolerance.

``leg.py`` (joint angles -> pedal pose), ``motor.py`` (intent -> joint motion: synergies and
habits), ``unit.py`` (the manufactured device and its load cells), ``model.py`` (the protocol,
``simulate_v2``), ``cohort.py`` (the shipped cohort v2). See docs/subjects.md, "v2".
"""

from .cohort import (
    COHORT_V2_POPULATION,
    COHORT_V2_SEED_BASE,
    PopulationV2,
    cohort_params_v2,
    draw_params_v2,
    shipped_path_v2,
    simulate_cohort_v2,
    write_cohort_v2,
)
from .leg import JOINTS, Leg, LegParams
from .model import MODEL_NAME, MODEL_VERSION, SubjectModelV2, SubjectParamsV2, simulate_v2
from .motor import Habits
from .unit import Unit, UnitParams

__all__ = [
    "COHORT_V2_POPULATION", "COHORT_V2_SEED_BASE", "PopulationV2", "cohort_params_v2",
    "draw_params_v2", "shipped_path_v2", "simulate_cohort_v2", "write_cohort_v2", "JOINTS", "Leg",
    "LegParams", "MODEL_NAME", "MODEL_VERSION", "SubjectModelV2", "SubjectParamsV2", "simulate_v2",
    "Habits", "Unit", "UnitParams",
]
