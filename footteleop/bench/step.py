"""Latency that isolates the software: a foot-force step and foot sines through the live
pipeline, ours vs the paper's filter (moving average of 9 at 50 Hz), same pipeline, seeds, noise.

From the arrival of the first step sample (t = 0):

- ``onset_ms``: until the tool tip has moved 50 um from where it was before the step;
- ``added_delay_ms``: t50 - t50*, where t50 is when the tip has covered 50 % of its move and
  t50* the same for the **time-optimal** motion under the same Ruckig limits: an offline Ruckig
  trajectory (``Ruckig.calculate``, ``Trajectory.at_time``; same limits, ``Synchronization.No``
  as the online smoother) from the smoother's state at t = 0 to the final target (the command
  law's output at the end of the hold), mapped to the tip by the IK's target map
  ``RcmIK.target(r)``. t50* is what the surgical speed limits cost and no filter can beat; the
  difference is what the filter, mapping and command add;
- ``rest_jitter``: tip RMS jitter with the foot still at the step target (noise only);
- ``tracking``: gain and lag of the tip against a foot sine of 0.5 / 1 / 2 Hz about the middle
  of the step's range, its amplitude chosen so that the ideal RCM motion stays at half the
  Ruckig limits (velocity, acceleration, jerk) at 2 Hz: the limits never act, so gain and lag
  are the filter's. Reference: the static response (noise-free holds at centre +- amplitude);
  gain = fitted tip amplitude along that direction / the static one, lag = -phase / (2 pi f).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .inputs import DT, _keep_engaged, make_pipeline


#: Step test: foot intent (x, y, phi, theta) at rest and after the step, as fractions of the
#: device workspace; rest is inside the zero band (no command) but the foot is on the pedal
#: (beyond the deadman's tolerance), the step lands well inside the elastic range.
STEP_AXES = {"x": 0, "y": 1, "phi": 2, "theta": 3}
STEP_REST, STEP_TO = 0.2, 0.6
#: onset threshold: the tip has moved this far (m)
ONSET_M = 50e-6
#: foot sine frequencies (Hz) of the tracking test
SINE_HZ = (0.5, 1.0, 2.0)


def _sensor_noise() -> float:
    """The cohort's load-cell white noise sd, N (footteleop.subjects.SubjectParams default)."""
    from footteleop.subjects import SubjectParams

    return float(SubjectParams.__dataclass_fields__["sensor_noise_n"].default)


def step_trial(filter_kind: str, seed: int, axis: str = "x", fs: float = 50.0,
               noise_sd: float | None = None, rest_s: float = 2.0, hold_s: float = 3.0) -> dict:
    """One foot-force step through a fresh Pipeline at 1 kHz, samples at ``fs`` (held between).

    Forces: ``forces_from_intent`` at STEP_REST of the workspace on ``axis`` for rest_s, then at
    STEP_TO for hold_s, plus white noise (noise_sd N, seeded) on every sample. Returns, from the
    arrival of the first step sample: the delay until the tool tip has covered 50 % of its move
    (move = mean tip over the last second minus the tip before the step), the same for the
    command law's output r_target (before Ruckig) and for Ruckig's output r (before the IK), and
    the tip jitter (RMS distance to the mean
    tip, m) over the last second of the hold and over the last second of the rest.
    """
    noise_sd = _sensor_noise() if noise_sd is None else noise_sd
    pipe, _, label = make_pipeline(fs, filter_kind)
    dev = pipe.device
    ws = np.asarray(dev.workspace, float)
    j = STEP_AXES[axis]
    rest, to = np.zeros(4), np.zeros(4)
    rest[j], to[j] = STEP_REST * ws[j], STEP_TO * ws[j]
    f_rest, f_to = dev.forces_from_intent(*rest), dev.forces_from_intent(*to)
    rng = np.random.default_rng(seed)
    per = int(round(1.0 / (fs * DT)))           # control cycles per sample
    n_rest, n_hold = int(rest_s / DT) // per * per, int(hold_s / DT)
    n = n_rest + n_hold
    arm = pipe.arm
    data, fid = arm.model.createData(), arm.tool_frame
    tip = np.empty((n, 3))
    cmd = np.empty((n, 4))
    smooth = np.empty((n, 4))
    state0 = None
    for k in range(n):
        f = None
        if k % per == 0:
            f = (f_rest if k < n_rest else f_to) + rng.normal(0.0, noise_sd, 8)
        if k == n_rest:                           # the smoother's state as the step arrives
            tr = pipe.trajectory
            state0 = (tr.position.copy(), tr.velocity.copy(), tr.acceleration.copy())
        o = pipe.step(f, k * DT)
        _keep_engaged(pipe, o)
        pin.framesForwardKinematics(arm.model, data, o.q)
        tip[k] = data.oMf[fid].translation
        cmd[k] = o.r_target
        smooth[k] = o.r
    last = int(1.0 / DT)

    def delay(x):                                 # x (n, d): displacement norm from before the step
        d = np.linalg.norm(x[n_rest:] - x[n_rest - 1], axis=1)
        move = np.linalg.norm(x[-last:].mean(axis=0) - x[n_rest - 1])
        hit = np.nonzero(d >= 0.5 * move)[0]
        return (hit[0] * DT if hit.size and move > 0 else float("nan")), move

    def jitter(x):
        return float(np.sqrt(np.mean(np.sum((x - x.mean(axis=0)) ** 2, axis=1))))

    d_tip, move = delay(tip)
    d_cmd, _ = delay(cmd)
    d_smooth, _ = delay(smooth)
    moved = np.nonzero(np.linalg.norm(tip[n_rest:] - tip[n_rest - 1], axis=1) >= ONSET_M)[0]
    onset = moved[0] * DT if moved.size else float("nan")
    t50_opt, t_opt, onset_opt = optimal_t50(pipe, state0, cmd[-1])
    return {"tip_delay_s": d_tip, "cmd_delay_s": d_cmd, "smoothed_delay_s": d_smooth,
            "onset_s": float(onset), "optimal_onset_s": onset_opt,
            "optimal_t50_s": t50_opt, "optimal_duration_s": t_opt,
            "added_delay_s": d_tip - t50_opt,
            "tip_move_m": float(move),
            "hold_jitter_m": jitter(tip[-last:]), "rest_jitter_m": jitter(tip[n_rest - last:n_rest]),
            "label": label}


def optimal_t50(pipe, state0, target) -> tuple[float, float, float]:
    """(t50*, duration, onset*) of the time-optimal move under the pipeline's own Ruckig limits
    (onset*: when that tip has moved ONSET_M).

    An offline Ruckig trajectory (no control period: ``Ruckig(dofs)``, ``calculate``) from
    ``state0`` = (r, dr, ddr) of the smoother as the step arrived to ``target`` (the final r*,
    at rest), sampled every ms with ``Trajectory.at_time`` and mapped to the tip by the IK's
    target map ``RcmIK.target(r)``; t50* is when that tip has covered 50 % of its move.
    """
    from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

    sm = pipe.trajectory.smoother
    p0, v0, a0 = state0
    inp = InputParameter(sm.dofs)
    inp.current_position, inp.current_velocity = p0.tolist(), v0.tolist()
    inp.current_acceleration = a0.tolist()
    inp.target_position = np.asarray(target, float).tolist()
    inp.max_velocity, inp.max_acceleration = sm.v_max.tolist(), sm.a_max.tolist()
    inp.max_jerk = sm.j_max.tolist()
    inp.synchronization = Synchronization.No
    traj = Trajectory(sm.dofs)
    res = Ruckig(sm.dofs).calculate(inp, traj)
    if res not in (Result.Working, Result.Finished):
        return float("nan"), float("nan"), float("nan")
    ik = pipe.ik.ik
    tip0 = np.asarray(ik.target(p0)[1], float)
    tip1 = np.asarray(ik.target(np.asarray(target, float))[1], float)
    move = np.linalg.norm(tip1 - tip0)
    onset = float("nan")
    for t in np.arange(0.0, traj.duration + DT, DT):
        tip = np.asarray(ik.target(np.asarray(traj.at_time(float(t))[0]))[1], float)
        d = np.linalg.norm(tip - tip0)
        if math.isnan(onset) and d >= ONSET_M:
            onset = float(t)
        if move > 0 and d >= 0.5 * move:
            return float(t), float(traj.duration), onset
    return float("nan"), float(traj.duration), onset


def _sine_amplitude(pipe, dr_dintent: np.ndarray, f_max: float, share: float = 0.5) -> float:
    """Foot-intent amplitude (fraction of the workspace) whose ideal RCM sine at ``f_max`` Hz
    uses ``share`` of the Ruckig velocity, acceleration and jerk limits on every DOF."""
    sm = pipe.trajectory.smoother
    w = 2 * math.pi * f_max
    gain = np.abs(dr_dintent)
    with np.errstate(divide="ignore"):
        lim = np.min([sm.v_max / w, sm.a_max / w ** 2, sm.j_max / w ** 3], axis=0) / gain
    return float(share * np.min(lim[np.isfinite(lim)]))


def _hold(pipe, f_rest, f, n: int, per: int, n_rest: int = 500):
    """Engage at rest (``n_rest`` cycles at f_rest: the clutch takes its reference there, as an
    operator would), then ``n`` noise-free cycles at forces f, from t = 0; returns (tip, r*) at
    the end (the pipeline's clock is then at ``(n_rest + n) * DT``)."""
    arm = pipe.arm
    data = arm.model.createData()
    for k in range(n_rest + n):
        o = pipe.step((f_rest if k < n_rest else f) if k % per == 0 else None, k * DT)
        _keep_engaged(pipe, o)
    pin.framesForwardKinematics(arm.model, data, o.q)
    return data.oMf[arm.tool_frame].translation.copy(), o.r_target.copy()


def _fit_sine(t, s, w: float, ref: float) -> tuple[float, float]:
    """Least-squares s ~ a sin(w t) + b cos(w t) + c -> (gain = |(a, b)| / ref, lag ms)."""
    A = np.stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)], axis=1)
    (a, b, _), *_ = np.linalg.lstsq(A, s, rcond=None)
    phase = math.atan2(b, a)                          # s = G sin(w t + phase)
    return float(math.hypot(a, b) / ref), float(-phase / w * 1e3)


def sine_trials(filters: dict, freqs=SINE_HZ, axis: str = "x", fs: float = 50.0, seed: int = 0,
                periods: int = 3, settle_s: float = 2.0, noise_sd: float | None = None) -> dict:
    """Tip gain and lag against a foot sine, per filter and frequency (see the module doc).

    filters: {name: filter kind}. Returns {name: {f: {"gain", "lag_ms"}}, "amplitude": ...}.
    """
    noise_sd = _sensor_noise() if noise_sd is None else noise_sd
    per = int(round(1.0 / (fs * DT)))
    j = STEP_AXES[axis]
    centre = 0.5 * (STEP_REST + STEP_TO)
    # the static map about the centre, noise-free, through the same pipeline (ours)
    pipe, _, _ = make_pipeline(fs, next(iter(filters.values())))
    dev = pipe.device
    ws = np.asarray(dev.workspace, float)

    def forces(frac):
        x = np.zeros(4)
        x[j] = frac * ws[j]
        return dev.forces_from_intent(*x)

    hold_n = int(1.5 / DT)
    d = 0.05
    kind0 = next(iter(filters.values()))
    f_rest = forces(STEP_REST)

    def static(frac):
        return _hold(make_pipeline(fs, kind0)[0], f_rest, forces(frac), hold_n, per)

    (_, r_lo), (_, r_hi) = static(centre - d), static(centre + d)
    amp = min(_sine_amplitude(pipe, (r_hi - r_lo) / (2 * d), max(freqs)), 0.15)
    (p_lo, rr_lo), (p_hi, rr_hi) = static(centre - amp), static(centre + amp)
    ur = rr_hi - rr_lo                               # the command law's output, same way
    r_ref = 0.5 * np.linalg.norm(ur)
    ur = ur / np.linalg.norm(ur)
    r_c = 0.5 * (rr_lo + rr_hi)
    u = p_hi - p_lo
    a_ref = 0.5 * np.linalg.norm(u)
    u = u / np.linalg.norm(u)
    p_c = 0.5 * (p_lo + p_hi)
    out = {"amplitude_of_workspace": amp, "centre_of_workspace": centre,
           "static_tip_amplitude_um": 1e6 * a_ref, "axis": axis}
    for name, kind in filters.items():
        res = {}
        for f in freqs:
            pipe, _, _ = make_pipeline(fs, kind)
            rng = np.random.default_rng(seed)
            arm = pipe.arm
            data = arm.model.createData()
            n_set = int(settle_s / DT)
            n_fit = int(round(periods / f / DT))
            # engage at rest, step to the centre, then the sine (settle_s not fitted)
            _hold(pipe, f_rest, forces(centre), hold_n, per)
            t_off = (500 + hold_n) * DT              # the pipeline's clock goes on from there
            w = 2 * math.pi * f
            s = np.empty(n_fit)
            sr = np.empty(n_fit)
            tt = np.empty(n_fit)
            fk = None
            for k in range(n_set + n_fit):
                t = k * DT
                if k % per == 0:
                    fk = forces(centre + amp * math.sin(w * t)) + rng.normal(0.0, noise_sd, 8)
                    o = pipe.step(fk, t_off + t)
                else:
                    o = pipe.step(None, t_off + t)
                _keep_engaged(pipe, o)
                if k >= n_set:
                    pin.framesForwardKinematics(arm.model, data, o.q)
                    s[k - n_set] = (data.oMf[arm.tool_frame].translation - p_c) @ u
                    sr[k - n_set] = (o.r_target - r_c) @ ur
                    tt[k - n_set] = t
            g, lag = _fit_sine(tt, s, w, a_ref)
            gc, lagc = _fit_sine(tt, sr, w, r_ref)
            res[f"{f:g}"] = {"gain": g, "lag_ms": lag, "command_gain": gc,
                             "command_lag_ms": lagc}
        out[name] = res
    return out


def bench_step_delay(trials: int = 5, axes=("x",), freqs=SINE_HZ, periods: int = 3,
                     settle_s: float = 2.0) -> dict:
    """``onset_ms``, ``added_delay_ms``, ``rest_jitter`` and ``tracking`` for our live filter and
    the paper's (moving average of 9 at 50 Hz) in the same pipeline, same seeds, same noise:
    medians over trials x axes (step), one seed per frequency (sines), all in one run.

    The headline ``rest_jitter`` is the tip jitter with the foot still at the step target (the
    noise passes the mapping there); at home the zero band holds the tip exactly still for both.
    """
    from footteleop.teleop import PipelineConfig

    ours = PipelineConfig.load().filter
    filters = {"ours": ours, "paper": "moving_average"}
    res = {}
    for name, kind in filters.items():
        rs = [step_trial(kind, seed, ax) for ax in axes for seed in range(trials)]
        res[name] = {k: float(np.nanmedian([r[k] for r in rs])) for k in rs[0] if k != "label"}
        res[name]["label"] = rs[0]["label"]
    noise = _sensor_noise()
    common = {"trials": trials, "axes": list(axes), "sample_hz": 50.0, "noise_sd_N": noise,
              "step": f"{STEP_REST:g} -> {STEP_TO:g} of the workspace", "synthetic": True,
              "filters": {"ours": ours, "paper": "moving_average (9)"}}
    o, p = res["ours"], res["paper"]
    sines = sine_trials(filters, freqs, periods=periods, settle_s=settle_s)
    return {
        "onset_ms": {"ours": 1e3 * o["onset_s"], "paper": 1e3 * p["onset_s"],
                     "optimal": 1e3 * o["optimal_onset_s"],
                     "threshold_um": ONSET_M * 1e6, "unit": "ms",
                     "definition": "force step arrival -> tip moved 50 um", **common},
        "added_delay_ms": {"ours": 1e3 * o["added_delay_s"], "paper": 1e3 * p["added_delay_s"],
                           "t50_ours": 1e3 * o["tip_delay_s"], "t50_paper": 1e3 * p["tip_delay_s"],
                           "t50_optimal_ours": 1e3 * o["optimal_t50_s"],
                           "t50_optimal_paper": 1e3 * p["optimal_t50_s"],
                           "command_ours": 1e3 * o["cmd_delay_s"],
                           "command_paper": 1e3 * p["cmd_delay_s"],
                           "tip_move_mm": 1e3 * o["tip_move_m"], "unit": "ms",
                           "definition": "tip at 50 % of its move minus the time-optimal time "
                                         "(offline Ruckig, same limits, same start state)",
                           **common},
        "rest_jitter": {"ours": 1e6 * o["hold_jitter_m"], "paper": 1e6 * p["hold_jitter_m"],
                        "at_home_ours": 1e6 * o["rest_jitter_m"],
                        "at_home_paper": 1e6 * p["rest_jitter_m"],
                        "unit": "um (tip, RMS)", **common},
        "tracking": {**sines, "unit": "gain (1 = static), lag ms", "sample_hz": 50.0,
                     "noise_sd_N": noise, "periods_fitted": periods, "synthetic": True,
                     "filters": common["filters"]},
    }
