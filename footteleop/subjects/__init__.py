"""Virtual subjects following the paper's protocol (section V-A): synthetic recordings.

``SubjectParams`` (one subject, JSON), ``simulate(params, device)`` -> Recording,
``draw_params(seed)``, the shipped cohort (``cohort_params()``, ``write_cohort(dir)``).
See docs/subjects.md for the model and the realism procedure.
"""

from .cohort import (
    COHORT_POPULATION,
    COHORT_SEED_BASE,
    COHORT_SIZE,
    Population,
    cohort_params,
    draw_params,
    shipped_path,
    simulate_cohort,
    subject_id,
    write_cohort,
)
from .model import MODEL_NAME, MODEL_VERSION, SubjectModel, SubjectParams, simulate
from .v2 import SubjectParamsV2, cohort_params_v2, draw_params_v2, shipped_path_v2, simulate_v2, write_cohort_v2

COHORTS = ("v1", "v2")


def cohort_dir(cohort: str = "v1"):
    """Folder of a shipped cohort: "v1" (data/subjects) or "v2" (data/subjects_v2)."""
    from ..errors import FootTeleopError
    from ..paths import SUBJECTS_DIR, SUBJECTS_V2_DIR

    if cohort not in COHORTS:
        raise FootTeleopError(f"unknown cohort {cohort!r}: use one of {', '.join(COHORTS)}")
    return SUBJECTS_DIR if cohort == "v1" else SUBJECTS_V2_DIR

__all__ = [
    "COHORT_POPULATION", "COHORT_SEED_BASE", "COHORT_SIZE", "Population", "cohort_params",
    "draw_params", "shipped_path", "simulate_cohort", "subject_id", "write_cohort",
    "MODEL_NAME", "MODEL_VERSION", "SubjectModel", "SubjectParams", "simulate",
    "COHORTS", "cohort_dir", "SubjectParamsV2", "cohort_params_v2", "draw_params_v2",
    "shipped_path_v2", "simulate_v2", "write_cohort_v2",
]
