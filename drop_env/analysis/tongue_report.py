"""Reading a tongue map: its summary (where each lobe count builds up, how fast, with
which response ratio; the multistable cells; the fold line), its figures, and the files
a later user loads instead of rerunning the map."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .modes import Modes
from .tongues import RATIOS, TongueMap

# Lobe counts 1..12 (index n - 1); 8, the lattice's own, is pale so the others stand out.
LOBE_COLOURS = ["#e6194b", "#f58231", "#ffe119", "#3cb44b", "#42d4f4", "#4363d8", "#911eb4", "#c6dbef",
                "#f032e6", "#9a6324", "#469990", "#808000"]
FOLDED_COLOUR, BLOWN_COLOUR, NONE_COLOUR = "#000000", "#8b0000", "#ffffff"


def _cell(tmap: TongueMap, i: int, start: int = 0) -> dict:
    d = (tmap.first, tmap.second)[start]
    return {"a": round(float(tmap.a[i]), 6), "f": round(float(tmap.f[i]), 6), "share": round(float(d["share"][i]), 4),
            "buildup": None if not np.isfinite(d["buildup"][i]) else round(float(d["buildup"][i]), 2),
            "ratio": RATIOS[int(d["ratio"][i])]}


def fold_line(tmap: TongueMap) -> dict:
    """Per a′: the highest f′ at which the first start folds (the fold edge), and a
    least-squares line f′ = intercept + slope·a′ through the edges."""
    folded = tmap.folded[0]
    edges = []
    for av in np.unique(tmap.a):
        m = (tmap.a == av) & folded
        if m.any():
            edges.append((float(av), float(tmap.f[m].max())))
    out = {"edge": [{"a": round(a, 6), "f": round(f, 6)} for a, f in edges]}
    if len(edges) >= 2:
        slope, intercept = np.polyfit(*np.array(edges).T, 1)
        out.update(intercept=round(float(intercept), 4), slope=round(float(slope), 4))
    return out


def summarize(tmap: TongueMap) -> dict:
    """The map in numbers: cell counts by outcome; per lobe count the settled cells of
    the first start, their a′ and f′ ranges, the cell of the highest share, the fastest
    build-up and the response ratios; the multistable cells; the fold line."""
    first = tmap.first
    settled = tmap.settled[0]
    stopped = tmap.folded[0] | tmap.blown_up[0]
    polygon = ~stopped & (first["ratio"] != 0)
    out = {
        "cells": int(tmap.a.size),
        "first_start": {
            "folded": int(tmap.folded[0].sum()), "blown_up": int(tmap.blown_up[0].sum()),
            "no_polygon": int((~stopped & (first["ratio"] == 0)).sum()),
            "unsettled": int((polygon & ~settled).sum()), "settled": int(settled.sum()),
        },
        "second_start": {"folded": int(tmap.folded[1].sum()), "blown_up": int(tmap.blown_up[1].sum()),
                         "settled": int(tmap.settled[1].sum()), "from_donor": int((tmap.donor >= 0).sum())},
        "lobes": {},
    }
    for n in np.unique(first["dominant"][settled]):
        m = settled & (first["dominant"] == n)
        idx = np.flatnonzero(m)
        best = idx[np.argmax(first["share"][idx])]
        fastest = idx[np.nanargmin(first["buildup"][idx])]
        ratios = {r: int((first["ratio"][idx] == k).sum()) for k, r in enumerate(RATIOS) if (first["ratio"][idx] == k).any()}
        out["lobes"][str(int(n))] = {
            "cells": int(m.sum()),
            "a_range": [round(float(tmap.a[idx].min()), 6), round(float(tmap.a[idx].max()), 6)],
            "f_range": [round(float(tmap.f[idx].min()), 6), round(float(tmap.f[idx].max()), 6)],
            "best": _cell(tmap, best), "fastest": _cell(tmap, fastest),
            "buildup_median": round(float(np.median(first["buildup"][idx])), 2),
            "buildup_max": round(float(np.max(first["buildup"][idx])), 2),
            "ratios": ratios,
        }
    ms = np.flatnonzero(tmap.multistable)
    pairs: dict = {}
    for i in ms:
        key = "/".join(map(str, sorted((int(first["dominant"][i]), int(tmap.second["dominant"][i])))))
        pairs[key] = pairs.get(key, 0) + 1
    out["multistable"] = {"cells": int(ms.size), "pairs": pairs,
                          "list": [{**_cell(tmap, i), "first": int(first["dominant"][i]),
                                    "second": int(tmap.second["dominant"][i])} for i in ms]}
    out["fold_line"] = fold_line(tmap)
    return out


def holding_constants(tmap: TongueMap, a_range, f_range) -> tuple[tuple[int, float, float], ...]:
    """Per lobe count, the constant (a′, f′) of the map inside the box that holds it best:
    among the cells whose first start settles in that count and whose second start does
    not settle in another (so the cell is no edge of two tongues), the highest share.
    Returns (lobes, a′, f′) triples, lobe counts ascending; counts without such a cell
    are left out."""
    first, settled = tmap.first, tmap.settled
    inside = ((tmap.a >= a_range[0] - 1e-9) & (tmap.a <= a_range[1] + 1e-9)
              & (tmap.f >= f_range[0] - 1e-9) & (tmap.f <= f_range[1] + 1e-9))
    out = []
    for n in np.unique(first["dominant"][settled[0]]):
        ok = inside & settled[0] & (first["dominant"] == n) & ~(settled[1] & (tmap.second["dominant"] != n))
        if ok.any():
            i = np.flatnonzero(ok)[np.argmax(first["share"][ok])]
            out.append((int(n), round(float(tmap.a[i]), 6), round(float(tmap.f[i]), 6)))
    return tuple(out)


def _rgba(tmap: TongueMap, start: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGBA image (n_f, n_a, 4) of a start: the dominant lobe count's colour, faded
    where it is not settled; white without a polygon; black folded; dark red blown up."""
    from matplotlib.colors import to_rgba

    av, fv, dom = tmap.grid("dominant", start)
    _, _, ratio = tmap.grid("ratio", start)
    _, _, settled = tmap.grid("settled", start)
    _, _, folded = tmap.grid("folded", start)
    _, _, blown = tmap.grid("blown_up", start)
    img = np.ones(dom.shape + (4,))
    for n in range(1, len(LOBE_COLOURS) + 1):
        img[dom == n] = to_rgba(LOBE_COLOURS[n - 1])
    faded = (settled == 0) & (dom > 0)
    img[faded, :3] = 0.35 * img[faded, :3] + 0.65
    img[(ratio == 0) & (dom > 0)] = to_rgba(NONE_COLOUR)
    img[folded == 1] = to_rgba(FOLDED_COLOUR)
    img[blown == 1] = to_rgba(BLOWN_COLOUR)
    img[np.isnan(dom)] = (0.5, 0.5, 0.5, 1.0)
    return av, fv, np.transpose(img, (1, 0, 2))


def _extent(av, fv):
    da = (av[1] - av[0]) / 2 if av.size > 1 else 0.5
    df = (fv[1] - fv[0]) / 2 if fv.size > 1 else 0.5
    return (av[0] - da, av[-1] + da, fv[0] - df, fv[-1] + df)


def _lobe_legend(ax, lobes, extra=True):
    from matplotlib.patches import Patch

    handles = [Patch(color=LOBE_COLOURS[n - 1], label=f"{n} lobe{'s' if n > 1 else ''}") for n in lobes]
    if extra:
        handles += [Patch(facecolor="0.8", edgecolor="0.6", label="faded: not settled"),
                    Patch(facecolor=NONE_COLOUR, edgecolor="0.6", label="no polygon (below floor)"),
                    Patch(color=FOLDED_COLOUR, label="folded"), Patch(color=BLOWN_COLOUR, label="blown up")]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)


def plot_tongues(tmap: TongueMap, path, modes: Modes | None = None, *, title: str = "") -> None:
    """The map of the first start coloured by dominant lobe count, with the 2·f lines of
    ``modes`` (ticks at the left edge in the colour of the mode's outer-ring lobe count,
    faint dotted lines across), the fold line and the rough f′ = 0.3 + 0.04 a′."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    av, fv, img = _rgba(tmap, 0)
    ext = _extent(av, fv)
    fig, ax = plt.subplots(figsize=(9.0, 7.0))
    ax.imshow(img, origin="lower", aspect="auto", extent=ext, interpolation="nearest")
    if modes is not None:
        f2 = 2 * modes.frequencies
        dom = modes.dominant_lobes(-1)
        tick = 0.04 * (ext[1] - ext[0])
        for i in range(modes.n_modes):
            if i in modes.zero_modes or not (ext[2] <= f2[i] <= ext[3]):
                continue
            n = int(dom[i])
            colour = LOBE_COLOURS[n - 1] if 1 <= n <= len(LOBE_COLOURS) else "0.3"
            ax.plot([ext[0] - tick, ext[0]], [f2[i], f2[i]], color=colour, lw=2.5, clip_on=False, solid_capstyle="butt")
            ax.axhline(f2[i], color="0.35", lw=0.4, ls=":", alpha=0.6)
    line = fold_line(tmap)
    if line["edge"]:
        e = np.array([(p["a"], p["f"]) for p in line["edge"]])
        ax.step(e[:, 0], e[:, 1] + (fv[1] - fv[0]) / 2, where="mid", color="#ff7f0e", lw=1.5, label="fold edge (measured)")
    aa = np.linspace(ext[0], ext[1], 2)
    ax.plot(aa, 0.3 + 0.04 * aa, "--", color="#ff7f0e", lw=1.0, label="f′ = 0.3 + 0.04 a′ (rough)")
    ax.set_xlim(ext[0] - 0.045 * (ext[1] - ext[0]), ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_xlabel("a′ (forcing amplitude)")
    ax.set_ylabel("f′ (forcing frequency, cycles per unit time)")
    leg = ax.legend(fontsize=7, loc="lower right")
    ax.add_artist(leg)
    lobes = sorted({int(n) for n in np.unique(tmap.first["dominant"]) if n > 0})
    _lobe_legend(ax, lobes)
    ax.set_title(title or "dominant lobe count of the outer ring under constant forcing, from the env reset state;"
                 "\nleft-edge ticks and dotted lines: 2 f of each linear mode (tick colour: its outer-ring lobe count)",
                 fontsize=8.5)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_tongue_details(tmap: TongueMap, path) -> None:
    """Three panels: the response ratio of the first start, its build-up time, and the
    second start's dominant lobe count with the multistable cells marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm

    fig, axes = plt.subplots(1, 3, figsize=(17, 6.2))
    av, fv, ratio = tmap.grid("ratio", 0)
    _, _, folded = tmap.grid("folded", 0)
    ext = _extent(av, fv)
    r = np.where(folded == 1, -1, ratio)
    cmap = ListedColormap(["#000000", "#ffffff", "#4c72b0", "#dd8452", "#bdbdbd"])
    im = axes[0].imshow(r.T, origin="lower", aspect="auto", extent=ext, cmap=cmap,
                        norm=BoundaryNorm(np.arange(-1.5, 4.5), cmap.N), interpolation="nearest")
    cb = fig.colorbar(im, ax=axes[0], ticks=range(-1, 4))
    cb.ax.set_yticklabels(["folded", "none", "1", "1/2", "other"])
    axes[0].set_title("response ratio f_n/f′ of the dominant lobe count (first start)", fontsize=9)

    _, _, b = tmap.grid("buildup", 0)
    bb = np.where(b > 0, b, np.nan)
    im = axes[1].imshow(bb.T, origin="lower", aspect="auto", extent=ext, cmap="viridis",
                        norm=LogNorm(vmin=max(np.nanmin(bb) if np.isfinite(bb).any() else 1.0, 1.0),
                                     vmax=max(tmap.protocol.duration - tmap.protocol.window, 10.0)),
                        interpolation="nearest")
    zero = np.where(b == 0, 1.0, np.nan)
    axes[1].imshow(zero.T, origin="lower", aspect="auto", extent=ext, cmap=ListedColormap(["#fde725"]),
                   interpolation="nearest", alpha=0.35)
    fig.colorbar(im, ax=axes[1], label="build-up time (time units; pale yellow: holds from t = 0)")
    axes[1].imshow(np.where(folded == 1, 1.0, np.nan).T, origin="lower", aspect="auto", extent=ext,
                   cmap=ListedColormap(["#000000"]), interpolation="nearest")
    axes[1].set_title("build-up time of the dominant share (white: not settled, black: folded)", fontsize=9)

    _, _, img = _rgba(tmap, 1)
    axes[2].imshow(img, origin="lower", aspect="auto", extent=ext, interpolation="nearest")
    ms = tmap.multistable
    axes[2].scatter(tmap.a[ms], tmap.f[ms], s=9, facecolors="none", edgecolors="k", linewidths=0.7,
                    label=f"multistable ({int(ms.sum())} cells)")
    axes[2].legend(fontsize=7, loc="lower right")
    lobes = sorted({int(n) for n in np.unique(tmap.second["dominant"]) if n > 0})
    _lobe_legend(axes[2], lobes, extra=False)
    axes[2].set_title("second start (neighbouring tongue's state): dominant lobe count", fontsize=9)
    for ax in axes:
        ax.set_xlabel("a′")
        ax.set_ylabel("f′")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _markdown(summary: dict) -> str:
    lines = ["| lobes | settled cells | a′ range | f′ range | best (a′, f′): share | fastest build-up (a′, f′): time "
             "| median build-up | ratios |", "|---:|---:|:---|:---|:---|:---|---:|:---|"]
    for n, s in sorted(summary["lobes"].items(), key=lambda kv: int(kv[0])):
        b, q = s["best"], s["fastest"]
        ratios = ", ".join(f"{k}: {v}" for k, v in s["ratios"].items())
        lines.append(f"| {n} | {s['cells']} | {s['a_range'][0]:g}–{s['a_range'][1]:g} | {s['f_range'][0]:g}–{s['f_range'][1]:g} "
                     f"| ({b['a']:g}, {b['f']:g}): {b['share']:.2f} | ({q['a']:g}, {q['f']:g}): {q['buildup']:g} "
                     f"| {s['buildup_median']:g} | {ratios} |")
    return "\n".join(lines) + "\n"


def write_tongue_report(tmap: TongueMap, out_dir, *, figures_dir=None, modes: Modes | None = None) -> dict:
    """Write ``tongues.npz`` (:meth:`TongueMap.save`), ``summary.json`` and
    ``summary.md`` (:func:`summarize`) into ``out_dir`` and ``tongues.png`` and
    ``tongues_details.png`` into ``figures_dir`` (default ``out_dir``); returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figs = Path(figures_dir) if figures_dir is not None else out
    figs.mkdir(parents=True, exist_ok=True)
    summary = summarize(tmap)
    paths = {"npz": tmap.save(out / "tongues.npz"), "summary": out / "summary.json", "md": out / "summary.md",
             "map": figs / "tongues.png", "details": figs / "tongues_details.png"}
    paths["summary"].write_text(json.dumps(summary, indent=1) + "\n")
    paths["md"].write_text(_markdown(summary))
    plot_tongues(tmap, paths["map"], modes)
    plot_tongue_details(tmap, paths["details"])
    return paths
