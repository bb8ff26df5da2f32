"""``footteleop energy --out DIR``: the paper's energy figure (Fig. 6b,c) for the device model.

Writes energy_phi.png (elastic energy vs yaw phi, at x = y = 0 and at x = +-1 cm) and
energy_xy.png (energy over (x, y) at phi = 0, surface and contour map). Energies in mJ relative
to home; unreachable poses (a spring past solid length) are left blank.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError

HELP = "plot the device's elastic energy vs yaw and vs (x, y) (paper Fig. 6b,c) as PNGs"


def configure(parser) -> None:
    parser.add_argument("--out", metavar="DIR", default=".", help="folder for the PNGs (created if needed)")
    parser.add_argument("--device", metavar="TOML", default="foot_interface.toml",
                        help="device description in robots/ or a path (default: the paper's prototype)")


def plot_energy(device, out_dir: str | Path) -> list[Path]:
    """Write energy_phi.png and energy_xy.png into out_dir; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"energy: cannot create output folder {out} ({exc})") from None
    ws = device.workspace
    paths = []

    # (b) energy vs yaw
    phi = np.radians(np.linspace(-15, 15, 601))
    fig, ax = plt.subplots(figsize=(6, 4))
    for x, style in ((0.0, "k-"), (0.01, "b--"), (-0.01, "r:")):
        e = device.elastic_energy(x, 0.0, phi) * 1e3
        ax.plot(np.degrees(phi), np.where(np.isfinite(e), e, np.nan), style, label=f"x = {x * 100:+.0f} cm, y = 0")
    for s in (-1, 1):
        ax.axvline(s * np.degrees(ws[2]), color="0.6", lw=0.8)
    ax.set_xlabel("yaw $\\phi$ (deg)")
    ax.set_ylabel("elastic energy (mJ, 0 at home)")
    ax.set_title("Elastic energy vs yaw (grey: $\\pm$12.5 deg workspace; curves end where a spring bottoms)", fontsize=8)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    p = out / "energy_phi.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)

    # (c) energy over (x, y)
    g = np.linspace(-ws[0], ws[0], 161)
    gy = np.linspace(-ws[1], ws[1], 161)
    X, Y = np.meshgrid(g, gy, indexing="xy")
    E = device.elastic_energy(X, Y, 0.0) * 1e3
    E = np.where(np.isfinite(E), E, np.nan)
    fig = plt.figure(figsize=(12, 5))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    ax3.plot_surface(X * 100, Y * 100, E, cmap="viridis", linewidth=0, antialiased=True)
    # whole-cm ticks and a small font: the default half-cm labels run into each other in 3D
    ticks = np.arange(-np.floor(ws[0] * 100), np.floor(ws[0] * 100) + 1)
    ax3.set_xticks(ticks)
    ax3.set_yticks(np.arange(-np.floor(ws[1] * 100), np.floor(ws[1] * 100) + 1))
    ax3.tick_params(labelsize=7, pad=1)
    ax3.set_xlabel("x (cm)", fontsize=9)
    ax3.set_ylabel("y (cm)", fontsize=9)
    ax3.set_zlabel("energy (mJ)", fontsize=9, labelpad=2)
    ax2 = fig.add_subplot(1, 2, 2)
    cs = ax2.contourf(X * 100, Y * 100, E, levels=20, cmap="viridis")
    ax2.plot(0, 0, "r+", ms=10)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x (cm, right)")
    ax2.set_ylabel("y (cm, forward)")
    fig.colorbar(cs, ax=ax2, label="elastic energy (mJ)")
    fig.suptitle("Elastic energy over (x, y) at $\\phi$ = 0: unique minimum at home (+)", fontsize=10)
    fig.subplots_adjust(left=0.02, right=0.95, wspace=0.25)
    p = out / "energy_xy.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    paths.append(p)
    return paths


def run(args) -> int:
    from ..device import FootInterface
    from ..paths import robot_file

    dev = FootInterface.from_toml(robot_file(args.device))
    for p in plot_energy(dev, args.out):
        print(p)
    return 0
