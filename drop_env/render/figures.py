"""Figures of a simulated run (the paper's Fig. 2a style), written as PNG."""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from ..observables import radii
from ..network.network import Network
from .network_plot import draw_network

# The zoomed panel shows this many forcing periods, enough to tell a response at f′/2
# or f′/4 from one at f′.
ZOOM_PERIODS = 8


def outer_layer_masses(network: Network, n: int = 3) -> list[tuple[int, int]]:
    """(layer, mass index) of the angle-0 mass of each of the outer ``n`` rings."""
    rings = range(max(1, len(network.layers) - n), len(network.layers))
    return [(k, network.layer_slices[k].start) for k in rings]


def radii_figure(path, times, positions, network: Network, *, a: float, f: float,
                 phase=None, forcing: bool = True, title: str = "", note: str = ""):
    """Radius time series of one mass of each of the outer three rings (top: the whole
    run; bottom: the last few forcing periods with the forcing a′ sin φ in grey) and the
    network at the last sample (right). ``times`` (T,), ``positions`` (T, N, 2), ``phase``
    (T,) the forcing phase of each sample. ``note`` is printed in red (e.g. a blow-up)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    times = np.asarray(times)
    positions = np.asarray(positions)
    fig = plt.figure(figsize=(13, 6.2), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.6, 1.0))
    ax_all = fig.add_subplot(grid[0, 0])
    ax_zoom = fig.add_subplot(grid[1, 0])
    ax_net = fig.add_subplot(grid[:, 1])

    masses = outer_layer_masses(network)
    r = radii(positions[:, [m for _, m in masses]])
    window = min(ZOOM_PERIODS / f if forcing and f > 0 else 10.0, times[-1] - times[0])
    zoom = times >= times[-1] - window
    for col, (layer, m) in enumerate(masses):
        label = f"layer {layer + 1} (mass {m}, {network.layers[layer]} in ring)"
        ax_all.plot(times, r[:, col], lw=0.6, label=label)
        ax_zoom.plot(times[zoom], r[zoom, col], lw=1.2)
    ax_all.set_ylabel("radius r′")
    ax_all.set_title("radius of one mass of each outer layer (layer 1 = centre)", fontsize=10)
    ax_all.legend(loc="upper right", fontsize=8)
    ax_zoom.set_xlabel("time t′")
    ax_zoom.set_ylabel("radius r′")
    ax_zoom.set_title(f"last {window:.3g} time units", fontsize=10)
    if forcing and phase is not None:
        ax_force = ax_zoom.twinx()
        ax_force.plot(times[zoom], a * np.sin(np.asarray(phase)[zoom]), color="0.6", lw=0.8, zorder=0)
        ax_force.set_ylabel("forcing a′ sin φ", color="0.45")
        ax_force.tick_params(axis="y", colors="0.45")

    last_phase = None if phase is None or not forcing else float(np.asarray(phase)[-1])
    artists = draw_network(ax_net, positions[-1], network, phase=last_phase, a=a if forcing else None)
    fig.colorbar(artists.springs, ax=ax_net, shrink=0.7, label="strain λ = length / rest length")
    ax_net.set_title(f"network at t′ = {times[-1]:.4g}", fontsize=10)
    if note:
        # As the x label, so that the layout makes room for it below the drawing.
        ax_net.set_xlabel(textwrap.fill(note, 60), color="tab:red", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.savefig(Path(path), dpi=110)
    plt.close(fig)
