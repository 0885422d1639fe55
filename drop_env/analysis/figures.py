"""The paper's figures, drawn from case runs (:mod:`drop_env.analysis.case_runs`).

Each function takes the CaseResult(s) it shows and a path, and writes one PNG (the
animation: one GIF). matplotlib is imported inside the functions, with the Agg backend.
"""
from __future__ import annotations

import numpy as np

from .case_runs import CaseResult
from ..observables import radii
from .return_map import return_map
from .spectra import spectrum


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _title(r: CaseResult) -> str:
    lk = r.locking
    got = lk.name if lk is not None else r.status
    return f"a′={r.case.a:g}, f′={r.case.f:g} (model f={r.f_model:.4g}): paper {r.case.ratio}, model {got}"


def _network(r: CaseResult):
    from ..network.network import Network

    return Network.from_spec(r.network_spec)


def _radii_panel(ax, r: CaseResult, periods: float = 12.0):
    if _stopped_panel(ax, r, "radii"):
        return
    net = _network(r)
    t = r.times
    keep = t >= t[-1] - periods / r.f_model
    for L in range(1, len(net.layers)):
        m = net.layer_slices[L].start
        ax.plot(t[keep], radii(r.positions[keep, m]), lw=1, label=f"layer {L + 1} (mass {m + 1})")
    ax.set_xlabel("t′")
    ax.set_ylabel("radius r′")
    ax.legend(fontsize=7, loc="upper right")


def _stopped_panel(ax, r: CaseResult, what: str) -> bool:
    """A run that stopped repeats its last good state, so its window has no motion to
    show: say so in the panel instead. Returns whether it did."""
    if r.status == "ok":
        return False
    ax.text(0.5, 0.5, f"no {what}: the run stopped\n({r.status})", transform=ax.transAxes,
            ha="center", va="center", fontsize=8)
    ax.set_axis_off()
    return True


def _spectrum_panel(ax, r: CaseResult, fmax_factor: float = 2.5):
    if _stopped_panel(ax, r, "spectrum"):
        return
    dt = float(r.times[1] - r.times[0])
    x = r.outer_radius
    s = spectrum(x, dt)
    force = spectrum(np.sin(r.phase), dt)
    keep = (s.frequency > 0) & (s.frequency <= fmax_factor * r.f_model)
    ax.semilogy(s.frequency[keep], s.amplitude[keep], color="C0", lw=1, label="outer mass radius")
    ax.semilogy(force.frequency[keep], force.amplitude[keep] * s.amplitude[keep].max(), color="C1", lw=1,
                label="forcing sin φ (scaled)")
    for q, ls in ((1, "-"), (2, "--"), (4, ":"), (8, "-.")):
        ax.axvline(r.f_model / q, color="0.5", ls=ls, lw=0.7)
        ax.text(r.f_model / q, 1.02, f"f_p/{q}" if q > 1 else "f_p", transform=ax.get_xaxis_transform(),
                fontsize=6, ha="center")
    ax.set_xlabel("frequency (cycles per unit t′)")
    ax.set_ylabel("amplitude")
    ax.set_ylim(max(s.amplitude[keep].max() * 1e-6, 1e-12), s.amplitude[keep].max() * 3)
    ax.legend(fontsize=7, loc="lower right")


def _inverted_panel(ax_pair, r: CaseResult):
    from ..render.network_plot import draw_network

    net = _network(r)
    inv = r.inverted
    idx = (inv.first, inv.second) if inv is not None else (len(r.times) - 1, len(r.times) - 1)
    for ax, i in zip(ax_pair, idx):
        draw_network(ax, r.positions[i], net, phase=float(r.phase[i]), a=r.case.a)
        ax.set_title(f"t′={r.times[i]:.2f}", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    if inv is not None:
        ax_pair[0].text(0.02, 0.02, f"pattern corr {inv.correlation:+.2f}, size {inv.size:.3f}, "
                                    f"{inv.lobes} lobes: {'inverted' if inv.found else 'not inverted'}",
                        transform=ax_pair[0].transAxes, fontsize=6)


def figure_radii_spectra_polygons(results: list[CaseResult], path, title: str) -> None:
    """Paper Fig. 2/3: radii of one mass per layer, spectra of an outer mass and of the
    forcing, and the most inverted pair of shapes of each case given."""
    plt = _plt()
    n = len(results)
    fig = plt.figure(figsize=(12, 3.6 * (1 + n)))
    gs = fig.add_gridspec(1 + n, 2)
    _radii_panel(fig.add_subplot(gs[0, 0]), results[0])
    _spectrum_panel(fig.add_subplot(gs[0, 1]), results[0])
    for k, r in enumerate(results):
        axs = (fig.add_subplot(gs[1 + k, 0]), fig.add_subplot(gs[1 + k, 1]))
        _inverted_panel(axs, r)
        axs[0].set_ylabel(_title(r), fontsize=7)
    fig.suptitle(title + "\n" + _title(results[0]), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_spectrum(r: CaseResult, path, title: str) -> None:
    """Paper Fig. 4: spectra of an outer mass and of the forcing."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    _spectrum_panel(ax, r)
    ax.set_title(title + "\n" + _title(r), fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_quasi(r: CaseResult, path, title: str) -> None:
    """Paper Fig. 5: radius series of an outer mass, its spectrum, its return map."""
    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(14, 4))
    x = r.outer_radius
    axs[0].plot(r.times, x, lw=0.6)
    axs[0].set_xlabel("t′")
    axs[0].set_ylabel("radius of outer mass")
    _spectrum_panel(axs[1], r)
    rm = r.locking.loop if (r.locking is not None and r.locking.loop is not None) else return_map(x)
    axs[2].plot(rm.previous, rm.current, ".", ms=3)
    axs[2].set_xlabel("maximum i−1")
    axs[2].set_ylabel("maximum i")
    axs[2].set_title(f"return map: {rm.n_points} points, gap {np.degrees(rm.angular_gap):.0f}°, "
                     f"roughness {rm.roughness:.2f} → {'closed loop' if rm.closed else 'not a closed loop'}",
                     fontsize=7)
    fig.suptitle(title + "\n" + _title(r), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_asymmetric(results: list[CaseResult], path, title: str) -> None:
    """Paper Fig. 6: inverted shapes of the asymmetric cases, with quadrant counts."""
    from .shapes import quadrant_counts

    plt = _plt()
    fig, axs = plt.subplots(len(results), 2, figsize=(8, 4 * len(results)), squeeze=False)
    for row, r in zip(axs, results):
        _inverted_panel(row, r)
        for ax, i in zip(row, (r.inverted.first, r.inverted.second) if r.inverted else ()):
            c = quadrant_counts(r.positions[i], axis_tolerance=r.axis_tolerance)
            ax.set_title(f"t′={r.times[i]:.2f}  quadrants I–IV: {', '.join(f'{v:g}' for v in c)}", fontsize=7)
        sym = r.symmetry
        row[0].set_ylabel(_title(r) + (f"\nsymmetric share {sym.fraction_symmetric:.2f}, max imbalance "
                                       f"{sym.max_imbalance:g}" if sym else ""), fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def figure_xy(results: list[CaseResult], path, title: str, periods: float = 40.0) -> None:
    """Paper Fig. 7: y′ against x′ of one outer mass (radial and tangential motion)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    for k, r in enumerate(results):
        keep = r.times >= r.times[-1] - periods / r.f_model
        p = r.positions[keep, r.mass]
        ax.plot(p[:, 0], p[:, 1], lw=0.8, color=f"C{k}", label=_title(r))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x′")
    ax.set_ylabel("y′")
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.12))
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def animation_gif(r: CaseResult, path, *, periods: float = 4.0, frames: int = 60) -> None:
    """The network over ``periods`` forcing periods (the paper's multimedia view)."""
    import imageio.v2 as imageio

    from ..render.network_plot import draw_network

    plt = _plt()
    net = _network(r)
    start = int(np.searchsorted(r.times, r.times[-1] - periods / r.f_model))
    idx = np.linspace(start, len(r.times) - 1, frames).astype(int)
    fig, ax = plt.subplots(figsize=(4, 4), dpi=80)
    art = draw_network(ax, r.positions[idx[0]], net, phase=float(r.phase[idx[0]]), a=r.case.a)
    ax.set_xticks([])
    ax.set_yticks([])
    ttl = ax.set_title("", fontsize=7)
    images = []
    for i in idx:
        art.update(r.positions[i], phase=float(r.phase[i]), a=r.case.a)
        ttl.set_text(f"a′={r.case.a:g}, f′={r.case.f:g}, t′={r.times[i]:.2f}")
        fig.canvas.draw()
        images.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    imageio.mimsave(path, images, duration=0.08, loop=0)


def figure_strobe(results: list[CaseResult], path, title: str) -> None:
    """The outer-mass radius sampled once per forcing period from t′ = 0, one panel per
    case: how long the switch-on ringing lasts before the response repeats."""
    from .locking import stroboscopic

    plt = _plt()
    n = len(results)
    cols = 2
    rows = (n + 1) // cols
    fig, axs = plt.subplots(rows, cols, figsize=(11, 2.2 * rows), squeeze=False)
    for ax, r in zip(axs.ravel(), results):
        dt = float(r.times[1] - r.times[0])
        s = stroboscopic(r.outer_radius, dt, r.f_model, float(r.times[0]))
        ax.plot(r.times[0] + np.arange(s.size) / r.f_model, s, ".", ms=1.5)
        ax.set_title(_title(r), fontsize=7)
        ax.set_xlabel("t′", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in axs.ravel()[n:]:
        ax.axis("off")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
