"""The shipped synthetic cohort: ten virtual subjects drawn from one population with fixed seeds.

:class:`Population` holds the cohort-level knobs (the only thing the realism procedure of
docs/subjects.md tunes, using the kinematic method's results only); :func:`draw_params` turns a
population and a seed into one subject's :class:`~footteleop.subjects.model.SubjectParams`.
Subject ``k`` (1..10) has seed ``COHORT_SEED_BASE + k`` and id ``subjectKK``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..directions import SINGLE
from ..paths import SUBJECTS_DIR
from ..recording import Recording, write_recording
from .model import SubjectParams, simulate

COHORT_SIZE = 10
COHORT_SEED_BASE = 1000


@dataclass
class Population:
    """Distribution of subject parameters (normalised DOF units; times in s).

    Off-diagonal coupling M[j, i] ~ N(0, (coupling * col[i] * skill)^2) with a per-subject
    log-normal ``skill`` factor (sd ``skill_sd``): subjects differ in how cleanly they isolate a
    DOF; ``col`` makes torsion (phi) the hardest DOF to produce alone and F/B the easiest, as the
    paper's foot-path errors (section V-C).
    """

    coupling: float = 0.19
    col: tuple = (1.0, 0.55, 1.6, 1.0)          # intended x, y, phi, theta
    skill_sd: float = 0.35
    coupling_max: float = 0.6                    # no subject couples more than this
    even_frac: float = 0.25                      # sd of the sign-independent part / coupling
    reach_mean: float = 1.0
    reach_sd: float = 0.08
    iso_prob: float = 0.35                       # chance an axis/sign is pushed isometric
    iso_reach: tuple = (1.15, 1.6)               # reach of an isometric push (uniform)
    lag_max: float = 0.12
    t_out: tuple = (0.6, 1.1)
    t_back: tuple = (0.6, 1.0)
    rest: tuple = (0.6, 1.2)
    duration_cv: float = 0.1
    trial_gain_sd: float = 0.06
    trial_coupling_sd: float = 0.04
    session_shift_sd: float = 0.10
    diag_balance_sd: float = 0.6
    diag_balance_trial_sd: float = 0.12
    motor_noise: tuple = (0.02, 0.05)
    tremor_amp: tuple = (0.003, 0.01)
    tremor_hz: tuple = (8.0, 12.0)
    home_offset_sd: float = 0.02
    sensor_noise_n: float = 0.02
    drift_n: float = 0.005
    #: per-subject overrides applied after drawing (documented quirks), {id: {field: value}}
    quirks: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


def draw_params(seed: int, pop: Population | None = None, subject: str | None = None) -> SubjectParams:
    """One subject's parameters from the population, deterministic in ``seed``."""
    pop = pop or COHORT_POPULATION
    rng = np.random.default_rng([int(seed), 0])
    u = lambda lohi: float(rng.uniform(*lohi))
    skill = float(np.exp(pop.skill_sd * rng.standard_normal()))
    sd = pop.coupling * np.asarray(pop.col, float)[None, :] * skill
    off = np.clip(sd * rng.standard_normal((4, 4)), -pop.coupling_max, pop.coupling_max)
    M = np.eye(4) + off * (1.0 - np.eye(4))
    reach = pop.reach_mean + pop.reach_sd * rng.standard_normal((2, 4))
    iso = rng.random((2, 4)) < pop.iso_prob
    reach = np.where(iso, rng.uniform(*pop.iso_reach, (2, 4)), np.clip(reach, 0.75, 1.1))
    even = np.zeros((8, 4))
    for k, code in enumerate(SINGLE):
        i = ("R", "F", "LT", "TU").index(code) if code in ("R", "F", "LT", "TU") else \
            ("L", "B", "RT", "TD").index(code)
        even[k] = pop.even_frac * sd[0, i] * rng.standard_normal(4)
        even[k, i] = 0.0
    p = SubjectParams(
        subject=subject or f"seed{seed}",
        seed=int(seed),
        mixing=M.tolist(),
        reach_pos=reach[0].tolist(),
        reach_neg=reach[1].tolist(),
        even=even.tolist(),
        lag=rng.uniform(0.0, pop.lag_max, 4).tolist(),
        diag_balance=(pop.diag_balance_sd * rng.standard_normal(12)).tolist(),
        t_out=u(pop.t_out),
        t_back=u(pop.t_back),
        rest=u(pop.rest),
        duration_cv=pop.duration_cv,
        trial_gain_sd=pop.trial_gain_sd,
        trial_coupling_sd=pop.trial_coupling_sd,
        diag_balance_trial_sd=pop.diag_balance_trial_sd,
        session_shift_sd=pop.session_shift_sd,
        motor_noise=u(pop.motor_noise),
        tremor_amp=u(pop.tremor_amp),
        tremor_hz=u(pop.tremor_hz),
        home_offset_sd=pop.home_offset_sd,
        sensor_noise_n=pop.sensor_noise_n,
        drift_n=pop.drift_n,
    )
    for key, value in pop.quirks.get(p.subject, {}).items():
        setattr(p, key, value)
    return p


#: The tuned population of the shipped cohort (docs/subjects.md, "Realism procedure").
COHORT_POPULATION = Population()


def subject_id(k: int) -> str:
    return f"subject{k:02d}"


def cohort_params(pop: Population | None = None) -> list[SubjectParams]:
    """The ten subjects' parameters (seeds COHORT_SEED_BASE + 1 .. + 10)."""
    return [draw_params(COHORT_SEED_BASE + k, pop, subject_id(k)) for k in range(1, COHORT_SIZE + 1)]


def simulate_cohort(pop: Population | None = None, device=None) -> list[Recording]:
    return [simulate(p, device) for p in cohort_params(pop)]


def write_cohort(out_dir: str | Path = SUBJECTS_DIR, device=None) -> list[Path]:
    """Regenerate subject01.csv ... subject10.csv in ``out_dir`` (bit for bit the shipped files)."""
    out = Path(out_dir)
    paths = []
    for p in cohort_params():
        paths.append(write_recording(out / f"{p.subject}.csv", simulate(p, device)))
    return paths


def shipped_path(k: int) -> Path:
    return SUBJECTS_DIR / f"{subject_id(k)}.csv"
