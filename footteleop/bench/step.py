"""``step_delay_ms`` and ``rest_jitter``: a foot-force step through the live pipeline, ours vs
the paper's filter (moving average of 9 at 50 Hz), same pipeline, same seeds, same noise."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .inputs import DT, _keep_engaged, make_pipeline


#: Step test: foot intent (x, y, phi, theta) at rest and after the step, as fractions of the
#: device workspace; rest is inside the zero band (no command) but the foot is on the pedal
#: (beyond the deadman's tolerance), the step lands well inside the elastic range.
STEP_AXES = {"x": 0, "y": 1, "phi": 2, "theta": 3}
STEP_REST, STEP_TO = 0.2, 0.6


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
    for k in range(n):
        f = None
        if k % per == 0:
            f = (f_rest if k < n_rest else f_to) + rng.normal(0.0, noise_sd, 8)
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
    return {"tip_delay_s": d_tip, "cmd_delay_s": d_cmd, "smoothed_delay_s": d_smooth,
            "tip_move_m": float(move),
            "hold_jitter_m": jitter(tip[-last:]), "rest_jitter_m": jitter(tip[n_rest - last:n_rest]),
            "label": label}


def bench_step_delay(trials: int = 5, axes=("x",)) -> dict:
    """``step_delay_ms`` and ``rest_jitter`` for our live filter and the paper's (moving average
    of 9 at 50 Hz) in the same pipeline, same seeds, same noise: medians over trials x axes.

    The headline ``rest_jitter`` is the tip jitter with the foot still at the step target (the
    noise passes the mapping there); at home the zero band holds the tip exactly still for both.
    """
    from footteleop.teleop import PipelineConfig

    ours = PipelineConfig.load().filter
    res = {}
    for name, kind in (("ours", ours), ("paper", "moving_average")):
        rs = [step_trial(kind, seed, ax) for ax in axes for seed in range(trials)]
        res[name] = {k: float(np.nanmedian([r[k] for r in rs])) for k in rs[0] if k != "label"}
        res[name]["label"] = rs[0]["label"]
    noise = _sensor_noise()
    common = {"trials": trials, "axes": list(axes), "sample_hz": 50.0, "noise_sd_N": noise,
              "step": f"{STEP_REST:g} -> {STEP_TO:g} of the workspace", "synthetic": True}
    return {
        "step_delay_ms": {"ours": 1e3 * res["ours"]["tip_delay_s"],
                          "paper": 1e3 * res["paper"]["tip_delay_s"],
                          "command_ours": 1e3 * res["ours"]["cmd_delay_s"],
                          "command_paper": 1e3 * res["paper"]["cmd_delay_s"],
                          "smoothed_ours": 1e3 * res["ours"]["smoothed_delay_s"],
                          "smoothed_paper": 1e3 * res["paper"]["smoothed_delay_s"],
                          "tip_move_mm": 1e3 * res["ours"]["tip_move_m"],
                          "filters": {"ours": ours, "paper": "moving_average (9)"},
                          "unit": "ms", **common},
        "rest_jitter": {"ours": 1e6 * res["ours"]["hold_jitter_m"],
                        "paper": 1e6 * res["paper"]["hold_jitter_m"],
                        "at_home_ours": 1e6 * res["ours"]["rest_jitter_m"],
                        "at_home_paper": 1e6 * res["paper"]["rest_jitter_m"],
                        "unit": "um (tip, RMS)", **common},
    }
