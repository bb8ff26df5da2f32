"""The command law's coupled tilt floor (command/law.py, footteleop/tilt_floor.py): tilt clipped
at max(lo_tilt, F(r_ins)), continuous while the insertion moves, no wind-up below it, the plain
box without it. Foot inputs here are synthetic."""

import math

import numpy as np
import pytest

from footteleop.command import HybridLaw, load_command_config
from footteleop.tilt_floor import TiltFloor

DT = 1e-3
CFG = load_command_config()
# the shipped [rcm] box (deg, m) and a floor of the shipped form: -12 deg at 20 mm rising to -20
# deg at 40 mm (the shipped floor reaches -20 at 70 mm, robots/scene.toml; the law's mechanics
# tested here do not depend on the depth, and the round numbers keep the expected values plain)
BOX_LO = np.array([math.radians(-60), math.radians(-20), 0.02, math.radians(-90)])
BOX_HI = np.array([math.radians(60), math.radians(25), 0.20, math.radians(90)])
FLOOR = TiltFloor.from_limits(BOX_LO[1], BOX_LO[2], math.radians(-12.0), 0.04)
TILT, INS = 1, 2


def make(floor=FLOOR, r_init=(0.0, 0.0, 0.08, 0.0), ramp=0.0):
    cfg = CFG.with_limits(BOX_LO, BOX_HI, floor)
    L = HybridLaw.from_config(cfg, r_init)
    L.engage_ramp = ramp
    L.latch(np.zeros(4), 0.0)
    return L


def test_floor_equation_and_config_limits():
    assert FLOOR.at(0.02) == pytest.approx(math.radians(-12.0))
    assert FLOOR.at(0.03) == pytest.approx(math.radians(-16.0))
    assert FLOOR.at(0.04) == FLOOR.at(0.12) == BOX_LO[1]
    L = make()
    # the law's own limits (teleop.toml tilt [-22, 22], insertion [25, 190] mm) intersect the box
    assert L.lo[TILT] == pytest.approx(BOX_LO[1]) and L.lo[INS] == pytest.approx(0.025)
    assert L.tilt_lower(0.025) == pytest.approx(math.radians(-14.0))
    assert L.tilt_lower(0.1) == pytest.approx(BOX_LO[1])


def _drive(L, u_tilt, u_ins):
    """Position part only (elastic mode): r = clip(r0 + s g u); returns R (n, 4)."""
    R = np.zeros((len(u_ins), 4))
    for k, (ut, ui) in enumerate(zip(u_tilt, u_ins)):
        r, _ = L.step(np.array([0.0, ut, ui, 0.0]), np.zeros(4), k * DT, DT)
        R[k] = r
    return R


def test_tilt_is_clipped_at_the_coupled_floor_and_follows_it_continuously():
    """Tilt commanded far below the box while the insertion sweeps 70 -> 25 (clip) -> 70 mm:
    r_tilt = max(lo_tilt, F(r_ins)) exactly, and it moves by at most s |d r_ins| per cycle."""
    L = make(r_init=(0.0, -0.2, 0.04, 0.0))               # tilt -11.5 deg - 12 deg gain
    n = 4000
    u_ins = np.cos(2 * np.pi * np.arange(n) / n)              # 40 +- 30 mm (gain)
    R = _drive(L, np.full(n, -1.0), u_ins)
    fl = np.maximum(L.lo[TILT], FLOOR.floor(R[:, INS]))
    raw = L.r0[TILT] + L.sg[TILT] * -1.0
    assert raw < fl.min()                                     # commanded below the floor throughout
    assert np.allclose(R[:, TILT], fl, rtol=0, atol=1e-15)
    assert R[:, INS].min() == pytest.approx(0.025)            # insertion reached its limit ...
    assert R[:, TILT].max() == pytest.approx(math.radians(-14.0))   # ... tilt the floor there
    step_t, step_i = np.abs(np.diff(R[:, TILT])), np.abs(np.diff(R[:, INS]))
    assert np.all(step_t <= FLOOR.slope * step_i + 1e-15)     # Lipschitz: continuous in r_ins
    assert R[-1, TILT] == pytest.approx(BOX_LO[1])            # back deep: the plain limit again


def test_without_the_floor_the_plain_box_holds():
    L = make(floor=None)
    assert L.tilt_floor is None and L.tilt_lower(0.025) == L.lo[TILT]
    L.reset([0.0, -0.2, 0.04, 0.0])
    L.latch(np.zeros(4), 0.0)
    R = _drive(L, np.full(50, -1.0), np.full(50, -1.0))
    assert R[-1, INS] == pytest.approx(0.025) and R[-1, TILT] == pytest.approx(BOX_LO[1])


def test_no_windup_below_the_coupled_floor_and_backing_out_is_immediate():
    """Rate push down in tilt for 10 s at 30 mm insertion (floor -16 deg): the command never goes
    below the floor, rho stops integrating at it, and the reversed push raises tilt at once."""
    L = make(r_init=(0.0, 0.0, 0.03, 0.0))
    src = int(L.source[TILT])
    e = np.zeros(4)
    e[src] = -50.0 / L.sk[TILT]                               # outward (down) beyond rate_max
    f30 = FLOOR.at(0.03)
    for k in range(10000):
        r, w = L.step(np.zeros(4), e, k * DT, DT)
        assert r[TILT] >= f30 - 1e-15 and r[INS] == pytest.approx(0.03)
    assert r[TILT] == pytest.approx(f30, abs=1e-4)
    raw = L.r0[TILT] + L.rho[TILT]
    assert raw >= f30 - 1e-9                                   # nothing integrated below it
    at = r[TILT]
    r, w = L.step(np.zeros(4), -e, 10.0, DT)
    assert r[TILT] > at and w[TILT] > 0                        # backs off on the first cycle


def test_withdrawing_on_the_floor_carries_tilt_and_keeps_the_mapping():
    """Tilt held on the floor by a rate push at 40 mm, then the insertion withdrawn to 25 mm and
    pushed back in (position part): tilt rides the floor up and comes back where it was; the
    rate part integrates nothing below the floor meanwhile (rho unchanged by the carrying)."""
    L = make(r_init=(0.0, 0.0, 0.04, 0.0))
    src = int(L.source[TILT])
    e = np.zeros(4)
    e[src] = -50.0 / L.sk[TILT]
    k = 0
    for _ in range(3000):                                      # onto the plain floor, -20 deg
        r, _ = L.step(np.zeros(4), e, k * DT, DT)
        k += 1
    before, rho = r[TILT], L.rho[TILT]
    assert before == pytest.approx(BOX_LO[1], abs=1e-4)
    g = L.sg[INS]
    prev = r.copy()
    for ui in np.r_[np.linspace(0, -0.015 / g, 500), np.linspace(-0.015 / g, 0, 500)]:
        r, _ = L.step(np.array([0.0, 0.0, ui, 0.0]), e, k * DT, DT)
        k += 1
        assert r[TILT] >= FLOOR.at(r[INS]) - 1e-15
        assert abs(r[TILT] - prev[TILT]) <= FLOOR.slope * abs(r[INS] - prev[INS]) + 1e-12
        prev = r.copy()
        assert L.rho[TILT] >= rho - 1e-9                       # no wind-up while carried
    assert r[INS] == pytest.approx(0.04) and r[TILT] == pytest.approx(before, abs=1e-6)


def test_reset_latch_and_clip_respect_the_floor():
    L = make()
    L.reset([0.0, -0.5, 0.0, 0.0])
    assert L.r[INS] == pytest.approx(0.025) and L.r[TILT] == pytest.approx(math.radians(-14.0))
    L.latch(np.zeros(4), 1.0, r0=[0.0, -0.5, 0.03, 0.0])
    assert L.r0[TILT] == pytest.approx(math.radians(-16.0))
    out = L.clip(np.array([0.0, -0.5, 0.1, 0.0]))
    assert out[TILT] == pytest.approx(BOX_LO[1])
