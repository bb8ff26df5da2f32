"""Plot the foot interface's elastic energy vs yaw and vs (x, y), as the paper's Fig. 6b,c.

Usage: python demos/plot_energy.py [OUT_DIR]   (same as `footteleop energy --out OUT_DIR`)
"""

import sys

from footteleop.commands.energy import plot_energy
from footteleop.device import FootInterface

if __name__ == "__main__":
    out = sys.argv[1] if len(sys.argv) > 1 else "energy-plots"
    dev = FootInterface.default()
    for path in plot_energy(dev, out):
        print(path)
    print(f"home energy {float(dev.elastic_energy(0, 0, 0)):.3g} J; "
          f"at x = 2 cm {float(dev.elastic_energy(0.02, 0, 0)) * 1e3:.3g} mJ; "
          f"at phi = 12.5 deg {float(dev.elastic_energy(0, 0, 0.2182)) * 1e3:.3g} mJ")
