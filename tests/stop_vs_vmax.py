"""Stop figures of the holds against the [trajectory] v_max scale (docs/teleop.md "Holds").

Not a test (no assertion): the measurement behind the table. Run from the repo root:
``python tests/stop_vs_vmax.py``. SYNTHETIC forces (the device model's readings of scripted
foot intents, as tests/test_holds.py); the figures are in simulated cycles, not wall time.
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from footteleop.device import FootInterface  # noqa: E402
from footteleop.mapping import fit_mapping  # noqa: E402
from footteleop.robot import load_scene  # noqa: E402
from test_holds import stop_figures, stop_run  # noqa: E402
from test_pipeline import subject9  # noqa: E402


def main(scales=(1.0, 0.9, 0.8, 0.7), kinds=("disengaged", "deadman")) -> None:
    dev = FootInterface.default()
    model = fit_mapping("kinematic", subject9(), dev)
    for s in scales:
        scene = load_scene()
        tr = scene.trajectory
        tr["v_max"] = list(np.asarray(tr["v_max"], float) * s)   # pan, tilt, insertion, roll
        for kind in kinds:
            f = stop_figures(*stop_run((dev, scene, model), kind))
            print(f"v_max x{s}: {kind}: {f['t_ms']:.0f} ms, {f['tip_mm']:.2f} mm, "
                  f"peak acc {f['acc_ratio']:.2f} x rating, RCM {f['rcm_mm'] * 1e3:.2f} um",
                  flush=True)


if __name__ == "__main__":
    main()
