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

__all__ = [
    "COHORT_POPULATION", "COHORT_SEED_BASE", "COHORT_SIZE", "Population", "cohort_params",
    "draw_params", "shipped_path", "simulate_cohort", "subject_id", "write_cohort",
    "MODEL_NAME", "MODEL_VERSION", "SubjectModel", "SubjectParams", "simulate",
]
