"""Drawing of one network state: springs coloured by strain, masses, forcing phase.

``draw_network`` puts a state on a matplotlib axes and returns the artists, whose
``update`` moves them to a new state; an animation or an env renderer redraws only
data, never the axes. ``network_rgb`` renders a state to an RGB array (H, W, 3).
matplotlib is imported inside the functions, so importing this module costs nothing.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..network.network import Network

STRAIN_CMAP = "RdBu_r"  # diverging: blue compressed (λ < 1), red stretched (λ > 1)
# Forced drops deform well beyond the lattice; a fixed frame this much larger than the
# outer ring keeps the frames of an animation from jumping.
FRAME_MARGIN = 1.6


def strains(positions, network: Network) -> np.ndarray:
    """Stretch λ = length / rest length of every spring: (..., E)."""
    p = np.asarray(positions)
    i, j = network.edges[:, 0], network.edges[:, 1]
    return np.linalg.norm(p[..., j, :] - p[..., i, :], axis=-1) / network.rest_lengths


def frame_half_width(network: Network) -> float:
    """Half width of the fixed square frame around the origin."""
    return FRAME_MARGIN * (len(network.layers) - 1)


def _check_positions(positions, network: Network) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.shape != (network.n_masses, 2):
        raise ValueError(
            f"positions have shape {p.shape}; draw one state of shape ({network.n_masses}, 2), "
            "e.g. record['positions'][member, sample]"
        )
    return p


def _check_limits(strain_limits) -> tuple[float, float]:
    lo, hi = (float(v) for v in strain_limits)
    if not (0.0 < lo < 1.0 < hi and np.isfinite(hi)):
        raise ValueError(f"strain_limits={strain_limits!r} must be (lo, hi) with 0 < lo < 1 < hi, e.g. (0.7, 1.3)")
    return lo, hi


@dataclass(eq=False)
class NetworkArtists:
    """The artists of a drawn network; ``update`` moves them to another state."""

    network: Network
    springs: object  # LineCollection
    masses: object  # Line2D of the free masses
    centre: object  # Line2D of the fixed centre mass
    hand: object | None = None  # Line2D: the clock hand of the forcing phase
    label: object | None = None  # Text: a′ sin φ or φ
    a: float | None = None

    def update(self, positions, *, phase=None, a=None) -> None:
        p = _check_positions(positions, self.network)
        self.springs.set_segments(p[self.network.edges])
        self.springs.set_array(strains(p, self.network))
        free = ~self.network.fixed
        self.masses.set_data(p[free, 0], p[free, 1])
        self.centre.set_data(p[~free, 0], p[~free, 1])
        if self.hand is not None and phase is not None:
            self._set_phase(float(phase), self.a if a is None else a)

    def _set_phase(self, phase: float, a) -> None:
        cx, cy, rad = _dial(self.network)
        # The hand turns counter-clockwise from 3 o'clock, like φ in the plane.
        self.hand.set_data([cx, cx + rad * np.cos(phase)], [cy, cy + rad * np.sin(phase)])
        if a is None:
            self.label.set_text(f"φ = {np.mod(phase, 2 * np.pi):.2f}")
        else:
            # round first so that a force of -0.001 does not print as "-0.00"
            self.label.set_text(f"a′ sin φ = {round(a * np.sin(phase), 2) + 0.0:+.2f}")


def _dial(network: Network) -> tuple[float, float, float]:
    """Centre and radius of the phase dial, in the top right corner of the frame."""
    h = frame_half_width(network)
    rad = 0.12 * h
    return h - 1.3 * rad, h - 1.3 * rad, rad


def draw_network(ax, positions, network: Network, *, phase=None, a=None,
                 strain_limits=(0.7, 1.3)) -> NetworkArtists:
    """Draw one state (N, 2) of ``network`` on ``ax``.

    Springs are a LineCollection coloured by strain λ (diverging colormap centred at
    λ = 1, clipped to ``strain_limits``); free masses are dots, the fixed centre a black
    square. The frame is square and fixed by the network's size. With ``phase`` (the
    forcing phase φ, radians) a dial in the top right corner shows φ as a clock hand and
    the force a′ sin φ when ``a`` (a′) is given. Returns the artists (see
    :class:`NetworkArtists`) so that frames can be redrawn by ``update``."""
    from matplotlib.collections import LineCollection
    from matplotlib.colors import TwoSlopeNorm
    from matplotlib.patches import Circle

    p = _check_positions(positions, network)
    lo, hi = _check_limits(strain_limits)
    springs = LineCollection(p[network.edges], cmap=STRAIN_CMAP,
                             norm=TwoSlopeNorm(vcenter=1.0, vmin=lo, vmax=hi), linewidths=1.5, zorder=1)
    springs.set_array(strains(p, network))
    ax.add_collection(springs)
    free = ~network.fixed
    (masses,) = ax.plot(p[free, 0], p[free, 1], "o", color="0.15", markersize=3.5, zorder=2)
    (centre,) = ax.plot(p[~free, 0], p[~free, 1], "s", color="black", markersize=6, zorder=3)
    h = frame_half_width(network)
    ax.set_xlim(-h, h)
    ax.set_ylim(-h, h)
    ax.set_aspect("equal", adjustable="box")
    # Springs at rest length are drawn near white: a grey ground keeps them visible.
    ax.set_facecolor("0.88")
    ax.set_xticks([])
    ax.set_yticks([])
    artists = NetworkArtists(network, springs, masses, centre, a=a)
    if phase is not None:
        cx, cy, rad = _dial(network)
        ax.add_patch(Circle((cx, cy), rad, fill=False, color="0.4", linewidth=1.0))
        (artists.hand,) = ax.plot([cx, cx], [cy, cy], color="tab:orange", linewidth=2.0)
        artists.label = ax.text(cx + rad * 1.2, cy - rad * 1.35, "", ha="right", va="top", fontsize=8)
        artists._set_phase(float(phase), a)
    return artists


@lru_cache(maxsize=4)
def _canvas(network: Network, size: tuple[int, int], with_phase: bool):
    """One figure per (network, size, dial) reused for every frame: building a figure
    costs far more than redrawing its data."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    dpi = 100
    fig = Figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    artists = draw_network(ax, network.positions, network, phase=0.0 if with_phase else None, a=None)
    return canvas, artists


def network_rgb(positions, network: Network, *, phase=None, a=None, size=(400, 400)) -> np.ndarray:
    """Render one state (N, 2) to an RGB image, uint8 of shape (height, width, 3) for
    ``size`` = (width, height) in pixels. See :func:`draw_network` for what is drawn."""
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size={size!r} must be (width, height) in pixels, e.g. (400, 400)") from None
    if not (16 <= w <= 4096 and 16 <= h <= 4096):
        raise ValueError(f"size={size!r} must be (width, height) with each in 16..4096 pixels, e.g. (400, 400)")
    canvas, artists = _canvas(network, (w, h), phase is not None)
    artists.a = a
    artists.update(positions, phase=phase, a=a)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
