"""Linear modes of the network about its static equilibrium, and their lobe content.

Small displacements ξ about the equilibrium obey ξ̈ = −H ξ (unit masses, the centre held
fixed; damping is cubic, so it has no linear part), H the Hessian of the spring energy
(:mod:`drop_env.physics.hessian`). Its eigenvalues ω² give the mode frequencies
f = ω/2π in cycles per unit time; for the pinned triangulated lattice one of them is the
rigid rotation's zero.

Each mode is read ring by ring: the radial and the tangential components of its
displacement on the ring's masses are decomposed over the lobe counts n = 0 .. n_ring/2
(the angular Fourier series at the masses' equilibrium angles, n = 0 the ring's
breathing or rotation). Amplitudes follow :func:`drop_env.observables.polygon_modes`
(a pattern A cos(nθ − φ) has amplitude A for every n), and a lobe count's *share* is its
squared amplitude over the sum of all of them, as in the polygon reward.

The lattice has S-fold symmetry (S = 8 for the default 1-8-16-24): a mode transforms
under a rotation by 2π/S with a phase e^{2πi m/S}, so its content lies only on the lobe
counts n ≡ ±m (mod S), e.g. {3, 5, 11, 13, ...} for m = 3. That *symmetry class* m is a
property of the mode; which n of the class dominates differs from ring to ring.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kernel.relax import relax
from ..network.network import Network
from ..physics.hessian import potential_hessian


@dataclass(frozen=True, eq=False)
class Modes:
    """The linear modes of a network, sorted by frequency (M = 2 × free masses).

    Attributes:
        network: the network.
        equilibrium: (N, 2) positions the modes are taken about.
        eigenvalues: (M,) eigenvalues ω² of the Hessian (unit masses).
        vectors: (M, N, 2) unit-norm displacement of every mass in each mode (0 on the
            fixed centre).
        radial_shares, tangential_shares: (M, R, K + 1) share of lobe count n = 0..K of
            the radial (tangential) displacement on ring r = 1..R (index r − 1); K the
            largest ring's n_ring/2, entries beyond a ring's own n_ring/2 are 0, and all
            are 0 where that part of the displacement is round-off (e.g. the radial part
            of a pure rotation).
        ring_weights: (M, R) fraction of the mode's squared displacement on each ring.
        radial_fractions: (M, R) fraction of each ring's squared displacement that is radial.
        symmetry_order: S, the lattice's rotational symmetry (gcd of the ring sizes).
        symmetry_class: (M,) the class m = 0..S/2 holding most of each mode's lobe content.
        class_purity: (M,) the share of the mode's lobe content (over all rings, weighted
            by ring weight, radial and tangential) in that class: 1 to round-off for a
            symmetric lattice.
    """

    network: Network
    equilibrium: np.ndarray
    eigenvalues: np.ndarray
    vectors: np.ndarray
    radial_shares: np.ndarray
    tangential_shares: np.ndarray
    ring_weights: np.ndarray
    radial_fractions: np.ndarray
    symmetry_order: int
    symmetry_class: np.ndarray
    class_purity: np.ndarray

    @property
    def frequencies(self) -> np.ndarray:
        """f = √(ω²)/2π in cycles per unit time (M,); a zero mode (|ω²| at round-off,
        or negative at a saddle) gets 0."""
        return np.sqrt(np.maximum(self.eigenvalues, 0.0)) / (2 * np.pi)

    @property
    def n_modes(self) -> int:
        return self.eigenvalues.size

    @property
    def zero_modes(self) -> np.ndarray:
        """Indices of the modes with |ω²| below 1e-9 (the rigid rotation)."""
        return np.flatnonzero(np.abs(self.eigenvalues) < 1e-9)

    def ring_lobes(self, ring: int) -> np.ndarray:
        """Lobe counts 0..n_ring/2 of ring ``ring`` (1 = innermost, -1 = outermost)."""
        r = self._ring(ring)
        return np.arange(self.network.layers[r] // 2 + 1)

    def dominant_lobes(self, ring: int = -1) -> np.ndarray:
        """The lobe count with the largest radial share on ``ring`` for every mode (M,)."""
        return np.argmax(self.radial_shares[:, self._ring(ring) - 1], axis=-1)

    def dominant_share(self, ring: int = -1) -> np.ndarray:
        """That lobe count's radial share (M,)."""
        return np.max(self.radial_shares[:, self._ring(ring) - 1], axis=-1)

    def _ring(self, ring: int) -> int:
        n_layers = len(self.network.layers)
        r = ring if ring > 0 else n_layers + ring
        if not 1 <= r < n_layers:
            raise ValueError(f"ring={ring} is not a ring of layers={self.network.layers} (1 .. {n_layers - 1}, or -1)")
        return r


def symmetry_class(n, order: int) -> np.ndarray:
    """The symmetry class m = min(n mod S, S − n mod S) of lobe count(s) n."""
    k = np.asarray(n) % order
    return np.minimum(k, order - k)


def ring_lobe_amplitudes(values, angles) -> np.ndarray:
    """Amplitudes of lobe counts n = 0..n_ring/2 of ``values`` (..., n_ring) sampled at
    ``angles`` (n_ring,): A_n = 2|c_n| for 0 < n < n_ring/2 and |c_n| for n = 0 and the
    Nyquist n_ring/2, c_n = mean(values e^{−inθ}), as in polygon_modes."""
    n_ring = len(angles)
    lobes = np.arange(n_ring // 2 + 1)
    c = np.asarray(values) @ np.exp(-1j * np.outer(angles, lobes)) / n_ring
    amp = 2.0 * np.abs(c)
    amp[..., 0] *= 0.5
    if n_ring % 2 == 0:
        amp[..., -1] *= 0.5
    return amp


# Squared displacement (of a unit-norm mode) below which a ring's radial or tangential
# part is round-off: its shares would be noise and are reported as 0.
ROUND_OFF = 1e-20


def _shares(amp: np.ndarray) -> np.ndarray:
    power = amp**2
    total = power.sum(axis=-1, keepdims=True)
    return np.divide(power, total, out=np.zeros_like(power), where=total > ROUND_OFF)


def linear_modes(network: Network, equilibrium=None) -> Modes:
    """The modes of ``network`` about ``equilibrium`` (N, 2) (default: :func:`relax`'s)."""
    if not isinstance(network, Network):
        raise ValueError(f"network={network!r} must be a drop_env.Network (Network.from_spec(spec))")
    x = relax(network).positions if equilibrium is None else np.asarray(equilibrium, dtype=float)
    if x.shape != (network.n_masses, 2):
        raise ValueError(f"equilibrium has shape {x.shape}; expected ({network.n_masses}, 2)")
    free = ~network.fixed
    w, v = np.linalg.eigh(potential_hessian(x[None], network.edges, network.rest_lengths, free)[0])
    M = w.size
    vectors = np.zeros((M, network.n_masses, 2))
    vectors[:, free] = v.T.reshape(M, -1, 2)

    rings = network.layer_slices[1:]
    R, K = len(rings), max(network.layers[1:]) // 2
    radial_sh = np.zeros((M, R, K + 1))
    tangential_sh = np.zeros((M, R, K + 1))
    ring_w = np.zeros((M, R))
    radial_frac = np.zeros((M, R))
    theta = np.arctan2(x[:, 1], x[:, 0])
    e_r = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    e_t = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
    radial = np.einsum("mnk,nk->mn", vectors, e_r)
    tangential = np.einsum("mnk,nk->mn", vectors, e_t)
    order = math.gcd(*network.layers[1:])
    classes = symmetry_class(np.arange(K + 1), order)
    content = np.zeros((M, order // 2 + 1))
    for r, sl in enumerate(rings):
        k = network.layers[r + 1] // 2 + 1
        sq_r = (radial[:, sl] ** 2).sum(axis=1)
        sq_t = (tangential[:, sl] ** 2).sum(axis=1)
        ring_w[:, r] = sq_r + sq_t
        radial_frac[:, r] = np.divide(sq_r, sq_r + sq_t, out=np.zeros(M), where=sq_r + sq_t > 0)
        radial_sh[:, r, :k] = _shares(ring_lobe_amplitudes(radial[:, sl], theta[sl]))
        tangential_sh[:, r, :k] = _shares(ring_lobe_amplitudes(tangential[:, sl], theta[sl]))
        for part, frac in ((radial_sh, radial_frac[:, r]), (tangential_sh, 1.0 - radial_frac[:, r])):
            weight = (ring_w[:, r] * frac)[:, None]
            np.add.at(content.T, classes[:k], (weight * part[:, r, :k]).T)
    content /= content.sum(axis=1, keepdims=True)
    return Modes(network, x, w, vectors, radial_sh, tangential_sh, ring_w, radial_frac, order,
                 np.argmax(content, axis=1), content.max(axis=1))


def mode_rows(modes: Modes) -> list[dict]:
    """One flat row per mode (the CSV table): frequency, class, and per ring r its
    weight, radial fraction, dominant radial lobe count and share, and the radial and
    tangential share of every lobe count n (columns ``ring{r}_radial_n{n}``, ...)."""
    rows = []
    f = modes.frequencies
    for i in range(modes.n_modes):
        row = {"mode": i, "eigenvalue": float(modes.eigenvalues[i]), "frequency": float(f[i]),
               "symmetry_class": int(modes.symmetry_class[i]), "class_purity": float(modes.class_purity[i])}
        for r in range(1, len(modes.network.layers)):
            lobes = modes.ring_lobes(r)
            row[f"ring{r}_weight"] = float(modes.ring_weights[i, r - 1])
            row[f"ring{r}_radial_fraction"] = float(modes.radial_fractions[i, r - 1])
            row[f"ring{r}_dominant_lobes"] = int(modes.dominant_lobes(r)[i])
            row[f"ring{r}_dominant_share"] = float(modes.dominant_share(r)[i])
            for part, shares in (("radial", modes.radial_shares), ("tangential", modes.tangential_shares)):
                for n in lobes:
                    row[f"ring{r}_{part}_n{n}"] = float(shares[i, r - 1, n])
        rows.append(row)
    return rows


def _markdown(modes: Modes, top: int = 3) -> str:
    R = len(modes.network.layers) - 1
    head = ("| mode | f | 2f | class m | outer ring radial lobe shares | ring weights (1..R) "
            "| outer radial fraction |\n|---:|---:|---:|---:|:---|:---|---:|\n")
    lines = []
    f = modes.frequencies
    for i in range(modes.n_modes):
        sh = modes.radial_shares[i, R - 1]
        best = [n for n in np.argsort(sh)[::-1][:top] if sh[n] >= 0.005]
        content = ", ".join(f"{n}: {sh[n]:.2f}" for n in best) or "(tangential only)"
        weights = " / ".join(f"{w:.2f}" for w in modes.ring_weights[i])
        lines.append(f"| {i} | {f[i]:.4f} | {2 * f[i]:.4f} | {modes.symmetry_class[i]} | {content} | {weights} "
                     f"| {modes.radial_fractions[i, R - 1]:.2f} |")
    return head + "\n".join(lines) + "\n"


def write_modes(modes: Modes, out_dir, figure=None) -> dict:
    """Write ``modes.csv`` (:func:`mode_rows`), ``modes.json`` (the same with the
    network and the shares as arrays per ring), ``modes.md`` (a summary table) and the
    figure (:func:`plot_modes`, default ``modes.png``) into ``out_dir``; returns the paths."""
    import csv
    import json
    from pathlib import Path

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows = mode_rows(modes)
    paths = {"csv": out / "modes.csv", "json": out / "modes.json", "md": out / "modes.md",
             "png": Path(figure) if figure is not None else out / "modes.png"}
    with open(paths["csv"], "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    net = modes.network
    doc = {
        "about": "Linear modes of the network about its static equilibrium (unit masses, centre fixed); "
                 "frequency in cycles per unit time; shares of lobe count n = 0..n_ring/2 of the radial and "
                 "tangential displacement on each ring (squared amplitudes as in polygon_modes, summing to 1).",
        "network": {"rule": net.spec.rule, "layers": list(net.layers)},
        "symmetry_order": modes.symmetry_order,
        "modes": [{
            "mode": i, "eigenvalue": float(modes.eigenvalues[i]), "frequency": float(modes.frequencies[i]),
            "symmetry_class": int(modes.symmetry_class[i]), "class_purity": float(modes.class_purity[i]),
            "rings": [{
                "ring": r, "masses": net.layers[r], "weight": float(modes.ring_weights[i, r - 1]),
                "radial_fraction": float(modes.radial_fractions[i, r - 1]),
                "radial_shares": modes.radial_shares[i, r - 1, :net.layers[r] // 2 + 1].round(6).tolist(),
                "tangential_shares": modes.tangential_shares[i, r - 1, :net.layers[r] // 2 + 1].round(6).tolist(),
            } for r in range(1, len(net.layers))],
        } for i in range(modes.n_modes)],
    }
    paths["json"].write_text(json.dumps(doc, indent=1) + "\n")
    f = np.delete(modes.frequencies, modes.zero_modes)
    paths["md"].write_text(
        f"# Linear modes of the {net.spec.rule} network {'-'.join(map(str, net.layers))}\n\n"
        f"{modes.n_modes} modes, {modes.zero_modes.size} zero mode(s); the others from f = {f.min():.4f} "
        f"to {f.max():.4f} cycles per unit time. Class m: the mode's lobe counts are n ≡ ±m "
        f"(mod {modes.symmetry_order}). 2f: the forcing frequency of its principal parametric resonance.\n\n"
        + _markdown(modes))
    plot_modes(modes, paths["png"])
    return paths


def plot_modes(modes: Modes, path, *, ring: int = -1, min_share: float = 0.02) -> None:
    """Frequency against lobe count on ``ring`` (default the outer one): one marker per
    mode and lobe count whose radial share there is at least ``min_share``, its area the
    share, its colour the mode's symmetry class; the right axis reads 2f, the forcing
    frequency of the mode's principal parametric resonance."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = modes._ring(ring)
    lobes = modes.ring_lobes(r)
    f = modes.frequencies
    S = modes.symmetry_order
    cmap = plt.get_cmap("viridis", S // 2 + 1)
    fig, ax = plt.subplots(figsize=(7.5, 6.2))
    for i in range(modes.n_modes):
        if i in modes.zero_modes:
            continue
        sh = modes.radial_shares[i, r - 1, lobes]
        keep = sh >= min_share
        ax.scatter(lobes[keep], np.full(keep.sum(), f[i]), s=220 * sh[keep], color=cmap(modes.symmetry_class[i]),
                   alpha=0.75, edgecolors="k", linewidths=0.4)
    for m in range(S // 2 + 1):
        ax.scatter([], [], s=60, color=cmap(m), edgecolors="k", linewidths=0.4, label=f"class m = {m}")
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=S // 2 + 1,
              title=f"symmetry class: lobe counts n ≡ ±m (mod {S})", title_fontsize=8)
    ax.set_xticks(lobes)
    ax.set_xlabel(f"lobe count n on ring {r} ({modes.network.layers[r]} masses)")
    ax.set_ylabel("mode frequency f (cycles per unit time)")
    ax.grid(alpha=0.3)
    sec = ax.secondary_yaxis("right", functions=(lambda y: 2 * y, lambda y: y / 2))
    sec.set_ylabel("2f: forcing frequency of its parametric resonance")
    net = modes.network
    ax.set_title(f"linear modes of the {net.spec.rule} network {'-'.join(map(str, net.layers))}: "
                 f"marker area = radial share of n on ring {r}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
