"""Work-precision study: error against cost for every integrator and step, and which
setting leaves the results a user reads unchanged.

    python benchmarks/work_precision.py [--quick] [--fig docs/figures/work_precision.png]

Short horizon. Each case starts from its perturbed lattice and runs to t = --horizon; the
error is the largest |x − x_ref| or |v − v_ref| of any coordinate at the checkpoints
t = 1, 2, ..., horizon, against scipy's DOP853 at rtol = atol = 1e-13 on the reference
force law (drop_env.physics.forces), restarted at each checkpoint so that no dense-output
interpolation enters. The reference's own error is estimated against DOP853 at scipy's
floor, rtol = atol = 2.5e-14; smaller errors are not measured. The cost is the number
of force evaluations per unit of simulated time (State.rhs_evals, rejected adaptive
steps included) and the wall time per unit time of one member (numba, B = 1, one thread,
best of --repeats). Cases: a gentle one, the paper's eight, a hard one (a′ = 20, f′ = 4
from the lattice shrunk until every spring has λ <= 0.2), all with axial damping, and
the gentle one undamped, the only case on which velocity Verlet is valid.

Equal accuracy. A setting matches the paper (RK4, h = 0.001) when its error is at most
the paper's on every damped case; the cheapest match sets cost_ratio = paper cost /
match cost (force evaluations; the wall-time ratio is printed too).

Long horizon. Trajectories of the paper's cases diverge over hundreds of time units
(the error grows with the motion's sensitivity), so there the comparison is on what a user
reads: drop_env.analysis.case_runs.run_cases with its default CaseRun, and with the
protocol of docs/REPRODUCTION.md (transient 300, window 150, sampled every 0.02), on the
eight cases as one batch, once per candidate setting, and per case the locking class, the dominant
lobe count and the spectrum's peak frequency (equal within the spectrum's resolution
1/window) against the paper's setting. Finer settings than the paper's show which of these
the paper's own setting has converged. run_cases samples at the step when the step is
longer than the protocol's sampling; such candidates are also read against the paper's
setting sampled alike, which separates the integrator's effect from the sampling's. The
settings picked are rerun from two more perturbation seeds.

Prints tables (markdown) as it goes and, last, one JSON line.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from dataclasses import dataclass, replace

import numba
import numpy as np
from tqdm import tqdm

from drop_env import Scene, build_kernel
from drop_env.analysis.case_runs import CaseRun, run_cases
from drop_env.analysis.paper_cases import PAPER_CASES
from drop_env.analysis.spectra import dominant_frequency
from drop_env.analysis.switch_on import settle
from drop_env.physics.reference import dop853_solution

REF_RTOL = 1e-13
FLOOR_RTOL = 2.5e-14  # scipy clips rtol at 100 eps = 2.2e-14
PAPER = ("rk4", 1e-3)  # integrator and step of the paper


# ----------------------------------------------------------------------------- cases

@dataclass(frozen=True)
class Case:
    """A forcing point and a start: positions scaled by ``shrink`` (1: the lattice), then
    perturbed by N(0, perturbation²) per coordinate (seed 0)."""

    name: str
    a: float
    f: float
    damping: str = "axial"
    perturbation: float = 0.01
    shrink: float = 1.0
    group: str = "paper"


def shrink_to(net, lam_max: float) -> float:
    """Factor that shrinks the lattice until its longest spring has stretch lam_max
    (as tests/test_hard_cases.py builds its hard starts)."""
    d = net.positions[net.edges[:, 1]] - net.positions[net.edges[:, 0]]
    return lam_max / float((np.linalg.norm(d, axis=1) / net.rest_lengths).max())


def short_cases(quick: bool) -> list[Case]:
    net = build_kernel(Scene(), "numpy").network
    paper = [Case(c.name, c.a, c.f) for c in PAPER_CASES]
    if quick:
        paper = [paper[0], paper[3]]  # the paper's main case and its strongest forcing
    s = shrink_to(net, 0.2)
    return ([Case("gentle", 1.0, 0.5, perturbation=0.001, group="gentle")] + paper
            + [Case("hard", 20.0, 4.0, perturbation=0.01 * s, shrink=s, group="hard"),
               Case("gentle-undamped", 1.0, 0.5, damping="none", perturbation=0.001, group="undamped")])


def start_of(case: Case, kernel):
    net = kernel.network
    return kernel.initial_state(1, positions=net.positions * case.shrink, perturbation=case.perturbation, rng=0)


# ----------------------------------------------------------------------------- settings

@dataclass(frozen=True)
class Setting:
    """An integrator and its step (fixed), or an adaptive pair with its tolerance and the
    reporting interval dt inside which it picks its own steps."""

    integrator: str
    dt: float
    adaptive: bool = False
    rtol: float = 1e-6

    @property
    def label(self) -> str:
        if self.adaptive:
            return f"{self.integrator} adaptive rtol {self.rtol:.0e}, interval {self.dt:g}"
        return f"{self.integrator} h={_step(self.dt)}"

    @property
    def family(self) -> str:
        """The curve a setting belongs to in the plot."""
        return f"{self.integrator} adaptive, interval {self.dt:g}" if self.adaptive else self.integrator

    def scene(self, damping: str, **extra) -> Scene:
        return Scene(integrator=self.integrator, dt=self.dt, adaptive=self.adaptive, rtol=self.rtol,
                     atol=self.rtol * 1e-2, damping=damping, **extra)


def _step(dt: float) -> str:
    """1/n steps as their decimal when short, else as 1/n."""
    n = round(1.0 / dt)
    return f"{dt:g}" if len(f"{dt:g}") <= 6 else f"1/{n}"


# Steps per unit time (h = 1/n, so that every step lands on the checkpoints) of each
# fixed-step method; denser near where each method reaches the paper's error.
FIXED_STEPS = {
    "euler": (1000, 2000, 5000, 10000, 20000),
    "midpoint": (200, 500, 1000, 2000, 5000, 10000),
    "heun": (200, 500, 1000, 2000, 5000, 10000),
    "rk3": (100, 200, 500, 1000, 2000, 5000),
    "bs32": (100, 200, 500, 1000, 2000, 5000),
    "rk4": (10, 20, 50, 100, 200, 500, 1000, 2000, 4000),
    "rk38": (50, 100, 200, 500, 1000, 2000),
    "rk6": (10, 20, 25, 40, 50, 80, 100, 110, 125, 160, 200, 250, 320, 400),
    "dop853": (10, 16, 20, 25, 32, 40, 50, 64, 80, 100, 125, 160, 200),
    "dopri5": (10, 20, 25, 50, 100, 125, 160, 200, 250, 320, 400, 500),
    "verlet": (200, 500, 1000, 2000, 5000, 10000),
}
QUICK_STEPS = {
    "euler": (1000, 10000), "midpoint": (500, 5000), "heun": (500, 5000), "rk3": (200, 2000),
    "bs32": (200, 2000), "rk4": (100, 200, 1000), "rk38": (100, 1000), "rk6": (50, 100, 110, 200),
    "dop853": (25, 40, 64),
    "dopri5": (50, 100, 200, 250), "verlet": (500, 5000),
}
RTOLS = {"dopri5": (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 3e-9, 1e-9, 3e-10, 1e-10, 3e-11, 1e-11, 3e-12, 1e-12),
         "bs32": (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)}
QUICK_RTOLS = {"dopri5": (1e-6, 1e-9, 1e-11), "bs32": (1e-5, 1e-8)}
INTERVALS = (0.01, 0.1)


def settings(quick: bool) -> list[Setting]:
    steps, rtols = (QUICK_STEPS, QUICK_RTOLS) if quick else (FIXED_STEPS, RTOLS)
    out = [Setting(name, 1.0 / n) for name, ns in steps.items() for n in ns]
    out += [Setting(name, interval, True, r) for name, rs in rtols.items() for interval in INTERVALS for r in rs]
    return out


def valid_on(setting: Setting, case: Case) -> bool:
    # Verlet needs forces that do not read the velocities: it runs on the undamped case
    # only, where every other method runs too.
    return case.damping == "none" or setting.integrator != "verlet"


# ----------------------------------------------------------------------------- reference

def reference(kernel, state, a: float, f: float, checkpoints, rtol: float) -> np.ndarray:
    """(len(checkpoints), 4 n_free) positions and velocities of the free masses by DOP853
    at rtol = atol = ``rtol``, restarted at every checkpoint; the forcing phase is 2π f t."""
    xs, vs = dop853_solution(kernel, state.positions[0], state.velocities[0], a, f, checkpoints,
                             rtol=rtol, atol=rtol)
    free = ~kernel.network.fixed
    n = len(checkpoints)
    return np.concatenate([xs[:, free].reshape(n, -1), vs[:, free].reshape(n, -1)], axis=1)


# ----------------------------------------------------------------------------- short horizon

@dataclass
class Point:
    """One setting on one case."""

    setting: Setting
    case: str
    error: float  # max over the checkpoints; inf when the run stopped
    error_end: float  # at t = horizon only
    evals: float  # force evaluations per unit time
    wall: float  # seconds per unit time, B = 1, one thread
    status: str


def measure(setting: Setting, case: Case, horizon: int, ref: np.ndarray, repeats: int) -> Point:
    """Error at the checkpoints against ``ref`` and cost of one member."""
    every = round(1.0 / setting.dt)  # substeps (or intervals) per checkpoint
    sc = setting.scene(case.damping, record=("positions", "velocities"), record_every=every)
    kernel = build_kernel(sc, "numba")
    start = start_of(case, kernel)
    n = every * horizon
    kernel.advance(start, every, case.a, case.f)  # warm: this scene's arrays and dispatch
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        roll = kernel.advance(start, n, case.a, case.f)
        best = min(best, time.perf_counter() - t0)
    st = roll.state
    evals = float(st.rhs_evals[0]) / horizon
    if st.status[0] != 0:
        return Point(setting, case.name, math.inf, math.inf, evals, best / horizon, st.reasons()[0])
    free = ~kernel.network.fixed
    x = roll.record["positions"][0][:, free].reshape(horizon, -1)
    v = roll.record["velocities"][0][:, free].reshape(horizon, -1)
    err = np.abs(np.concatenate([x, v], axis=1) - ref).max(axis=1)
    return Point(setting, case.name, float(err.max()), float(err[-1]), evals, best / horizon, "ok")


def batch_wall(setting: Setting, cases: list[Case], horizon: int, batch: int = 64) -> float:
    """Seconds per unit time and member at B = ``batch`` (one thread): the given cases
    repeated with different perturbation seeds, the shape of a sweep. An adaptive batch
    advances until its slowest member is done (finished members ride along), so this is
    the cost a sweep pays, not the mean of single runs."""
    kernel = build_kernel(setting.scene(cases[0].damping), "numba")
    net = kernel.network
    pick = [cases[i % len(cases)] for i in range(batch)]
    seeds = [k // len(cases) for k in range(batch)]
    pos = np.stack([net.positions * c.shrink + np.random.default_rng(seed).normal(0, c.perturbation, net.positions.shape)
                    for c, seed in zip(pick, seeds)])
    pos[:, net.fixed] = net.positions[net.fixed]
    a = np.array([c.a for c in pick])
    f = np.array([c.f for c in pick])
    start = kernel.initial_state(batch, positions=pos)
    every = round(1.0 / setting.dt)
    kernel.advance(start, every, a, f)
    t0 = time.perf_counter()
    kernel.advance(start, every * horizon, a, f)
    return (time.perf_counter() - t0) / horizon / batch


def is_paper(setting: Setting) -> bool:
    return (setting.integrator, setting.dt) == PAPER and not setting.adaptive


def paper_point(points: list[Point], case: str) -> Point:
    return next(p for p in points if p.case == case and is_paper(p.setting))


def summarise(points: list[Point], names: list[str], error: str = "error") -> list[dict]:
    """Per setting over the cases ``names``: whether its ``error`` (a Point field) is at
    most the paper's on every one, and its mean cost; sorted by mean force evaluations."""
    target = {c: getattr(paper_point(points, c), error) for c in names}
    rows = []
    for s in dict.fromkeys(p.setting for p in points):
        mine = {p.case: getattr(p, error) for p in points if p.setting == s and p.case in target}
        cost = {p.case: p for p in points if p.setting == s and p.case in target}
        if len(mine) != len(names):
            continue
        rows.append({"setting": s, "matches": all(mine[c] <= target[c] for c in names),
                     "worst_error_ratio": max(mine[c] / target[c] for c in names),
                     "evals": float(np.mean([cost[c].evals for c in names])),
                     "wall": float(np.mean([cost[c].wall for c in names]))})
    return sorted(rows, key=lambda r: r["evals"])


# ----------------------------------------------------------------------------- long horizon

def readings(results):
    """Per case what a user reads: class, lobe count, spectrum peak (NaN after a
    blow-up), and the classifier's confidence (how far from flipping the class was)."""
    out = []
    for r in results:
        if r.status != "ok":
            out.append(("blow-up", -1, float("nan"), float("nan")))
            continue
        x = r.outer_radius
        dt = float(r.times[1] - r.times[0])
        res = 1.0 / (x.size * dt)
        out.append((r.locking.name, int(r.lobes), dominant_frequency(x, dt, fmin=res), r.locking.confidence))
    return out


def protocol_cost(scene: Scene, run: CaseRun, cases) -> tuple[float, float]:
    """Force evaluations per unit time and member, and kernel wall seconds per unit time
    and member, of the protocol's integration (settle, then the window) for ``cases`` as
    one batch on one thread, without the analysis; run_cases does the same steps."""
    kernel = build_kernel(scene, "numba")
    a = np.array([c.a for c in cases])
    f = np.array([c.f for c in cases]) * run.f_scale
    st = kernel.initial_state(len(cases), perturbation=run.perturbation, rng=run.seed)
    every = max(1, int(round(run.sample_every / scene.dt)))
    n = int(round(run.window / scene.dt)) // every * every
    t0 = time.perf_counter()
    st = settle(kernel, st, a, f, run.transient, run.ramp)
    st = kernel.advance(st, n, a, f).state
    wall = time.perf_counter() - t0
    span = run.transient + n * scene.dt
    return float(st.rhs_evals.mean()) / span, wall / span / len(cases)


def long_candidates(quick: bool, sample_every: float, extra: list[Setting]) -> list[tuple[str, Setting]]:
    """(role, setting): the paper's, finer ones (to see what it has converged), cheaper
    ones; an adaptive candidate reports every ``sample_every``, the protocol's sampling."""
    iv = sample_every
    finer = [("finer", Setting("rk4", 5e-4)), ("finer", Setting("dopri5", iv, True, 1e-10))]
    cheaper = [Setting("rk4", 2e-3), Setting("rk4", 5e-3), Setting("rk4", 1e-2), Setting("rk4", 2e-2),
               Setting("rk4", 5e-2), Setting("rk4", 0.1),
               Setting("rk6", 1e-2), Setting("rk6", 2e-2), Setting("rk6", 4e-2), Setting("rk6", 5e-2), Setting("rk6", 0.1),
               Setting("dop853", 2e-2), Setting("dop853", 4e-2), Setting("dop853", 5e-2), Setting("dop853", 0.1),
               Setting("dopri5", 1e-2), Setting("dopri5", 2e-2), Setting("dopri5", 4e-2), Setting("dopri5", 5e-2),
               Setting("dopri5", 0.1),
               Setting("dopri5", iv, True, 1e-8), Setting("dopri5", iv, True, 1e-6), Setting("dopri5", iv, True, 1e-4),
               Setting("bs32", iv, True, 1e-5)]
    if quick:
        finer, cheaper = finer[:1], [Setting("rk4", 5e-3), Setting("rk6", 2e-2), Setting("dop853", 4e-2),
                                     Setting("dopri5", iv, True, 1e-6)]
    cand = [("paper", Setting(*PAPER))] + finer + [("cheaper", s) for s in cheaper]
    for s in extra:
        if all(s != c for _, c in cand):
            cand.append(("equal accuracy", s))
    return cand


def compare(read, base, resolution: float) -> dict:
    """Per case whether class, lobes and peak (within ``resolution``) agree."""
    same = {"class": [r[0] == b[0] for r, b in zip(read, base)],
            "lobes": [r[1] == b[1] for r, b in zip(read, base)],
            "peak": [abs(r[2] - b[2]) <= resolution for r, b in zip(read, base)]}
    return {**same, "all": all(all(v) for v in same.values()),
            "d_conf": max(abs(r[3] - b[3]) for r, b in zip(read, base))}


def sample_interval(setting: Setting, run: CaseRun) -> float:
    """The interval run_cases samples at: sample_every rounded to whole steps, at least one."""
    return max(1, int(round(run.sample_every / setting.dt))) * setting.dt


def long_horizon(run: CaseRun, candidates, bar) -> list[dict]:
    """run_cases on the paper's cases for every (role, setting), each read against the
    first (the paper's setting). A step longer than the protocol's sampling makes
    run_cases sample at the step, which changes what the classifier sees; so each such
    candidate is also read against the paper's setting sampled at the same interval,
    which isolates the integrator's part."""
    cases = PAPER_CASES
    resolution = 1.0 / run.window
    paper = candidates[0][1]
    base, base_at = None, {}
    rows = []
    for role, s in candidates:
        scene = s.scene("axial")
        t0 = time.perf_counter()
        read = readings(run_cases(scene, cases, run))
        t_cases = time.perf_counter() - t0
        evals, wall = protocol_cost(scene, run, cases)
        base = read if base is None else base
        iv = sample_interval(s, run)
        if math.isclose(iv, run.sample_every):
            same_sampling = compare(read, base, resolution)
        else:
            if iv not in base_at:
                base_at[iv] = readings(run_cases(paper.scene("axial"), cases, replace(run, sample_every=iv)))
            same_sampling = compare(read, base_at[iv], resolution)
        rows.append({"role": role, "setting": s, "read": read, **compare(read, base, resolution),
                     "sampled_every": iv, "all_same_sampling": same_sampling["all"],
                     "d_conf_same_sampling": same_sampling["d_conf"],
                     "evals": evals, "wall": wall, "seconds": t_cases})
        bar.update()
    return rows


# ----------------------------------------------------------------------------- output

def fmt_err(e: float) -> str:
    return "blow-up" if not math.isfinite(e) else f"{e:.1e}"


def print_per_case(points, cases, ref_err) -> dict:
    """Per damped case: the paper's error and cost, and the cheapest setting at most as
    wrong; returns that setting's point per case."""
    print("\n### Short horizon: the paper's RK4 h = 0.001 and its cheapest match, per case\n")
    print("| case | a′ | f′ | reference error | paper error | paper wall ms/unit | cheapest setting with error ≤ paper | "
          "its error | evals/unit | ratio (evals) | ratio (wall) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    best = {}
    for c in cases:
        if c.damping == "none":
            continue
        pp = paper_point(points, c.name)
        b = min((p for p in points if p.case == c.name and p.error <= pp.error), key=lambda p: p.evals)
        best[c.name] = b
        print(f"| {c.name} | {c.a:g} | {c.f:g} | {ref_err[c.name]:.1e} | {pp.error:.1e} | {pp.wall * 1e3:.2f} | "
              f"{b.setting.label} | {b.error:.1e} | {b.evals:.0f} | {pp.evals / b.evals:.2f} | {pp.wall / b.wall:.2f} |")
    return best


def families(settings_) -> list[str]:
    """Curve names in the order of the study's settings (fixed-step methods first)."""
    order = {s.family: i for i, s in enumerate(settings(False))}
    return sorted(set(s.family for s in settings_), key=lambda f: order.get(f, len(order)))


def print_per_family(rows, paper_row, title):
    """Per integrator (and adaptive interval): its cheapest setting that matches the
    paper on every case of ``rows``."""
    print(f"\n### Short horizon: cheapest setting per method with error ≤ the paper's on every case ({title})\n")
    print("| method | setting | worst error / paper's | evals/unit (mean) | wall ms/unit (mean, B = 1) | "
          "ratio (evals) | ratio (wall) |")
    print("|---|---|---|---|---|---|---|")
    for fam in families(r["setting"] for r in rows):
        ok = [r for r in rows if r["setting"].family == fam and r["matches"]]
        if not ok:
            print(f"| {fam} | none in the grid | | | | | |")
            continue
        r = ok[0]
        print(f"| {fam} | {r['setting'].label} | {r['worst_error_ratio']:.2f} | {r['evals']:.0f} | {r['wall'] * 1e3:.2f} | "
              f"{paper_row['evals'] / r['evals']:.2f} | {paper_row['wall'] / r['wall']:.2f} |")


def print_all_points(points, cases):
    print("\n### Every point: error (max over checkpoints), evals/unit, wall ms/unit\n")
    names = [c.name for c in cases]
    print("| setting | " + " | ".join(names) + " | evals/unit (mean) | wall ms/unit (mean) |")
    print("|---|" + "---|" * (len(names) + 2))
    for s in dict.fromkeys(p.setting for p in points):
        mine = {p.case: p for p in points if p.setting == s}
        cells = [fmt_err(mine[n].error) if n in mine else "" for n in names]
        pts = list(mine.values())
        print(f"| {s.label} | " + " | ".join(cells) + f" | {np.mean([p.evals for p in pts]):.0f} | "
              f"{np.mean([p.wall for p in pts]) * 1e3:.2f} |")


def print_long_table(rows, run: CaseRun, name: str):
    n = len(rows[0]["read"])
    print(f"\n### Long horizon, {name} protocol: run_cases, transient {run.transient:g}, window {run.window:g}, sampled every "
          f"{run.sample_every:g}; cases unchanged against the paper's setting (of {n})\n")
    print("| setting | role | sampled every | class | lobes | peak | all unchanged | max Δ confidence | "
          "against the paper's at equal sampling: all unchanged, max Δ confidence | evals/unit | "
          "kernel wall ms/unit/member (B = 8) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['setting'].label} | {r['role']} | {r['sampled_every']:g} | {sum(r['class'])} | {sum(r['lobes'])} | "
              f"{sum(r['peak'])} | {'yes' if r['all'] else 'no'} | {r['d_conf']:.2f} | "
              f"{'yes' if r['all_same_sampling'] else 'no'}, {r['d_conf_same_sampling']:.2f} | "
              f"{r['evals']:.0f} | {r['wall'] * 1e3:.3f} |")
    print("\nWhat each setting reads (class; lobes; peak frequency; confidence), the paper's first:\n")
    print("| case | " + " | ".join(r["setting"].label for r in rows) + " |")
    print("|---|" + "---|" * len(rows))
    for i, c in enumerate(PAPER_CASES):
        print(f"| {c.name} | " + " | ".join(f"{r['read'][i][0]}; {r['read'][i][1]}; {r['read'][i][2]:.3f}; "
                                           f"{r['read'][i][3]:.2f}" for r in rows) + " |")


def plot(points, cases, ref_err, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("gentle", "gentle: a′ = 1, f′ = 0.5"), ("paper", "paper's cases: worst of the eight"),
              ("hard", "hard: a′ = 20, f′ = 4, λ ≤ 0.2"), ("undamped", "gentle, undamped (Verlet valid)")]
    groups = {c.name: c.group for c in cases}
    present = [p for p in panels if p[0] in set(groups.values())]
    fams = families(p.setting for p in points)
    # A tableau keeps its colour and marker; its adaptive curves are dashed (interval 0.1)
    # or dotted (0.01) with open markers.
    tableaus = list(dict.fromkeys(p.setting.integrator for p in points))
    palette = [plt.get_cmap("tab10")(i) for i in range(10)] + ["k"]
    colour = {t: palette[i % len(palette)] for i, t in enumerate(tableaus)}
    mark = {t: "os^vDPXhp<>"[i % 11] for i, t in enumerate(tableaus)}
    style = {}
    for fam in fams:
        s0 = next(p.setting for p in points if p.setting.family == fam)
        ls = "-" if not s0.adaptive else ("--" if s0.dt >= 0.1 else ":")
        style[fam] = dict(color=colour[s0.integrator], marker=mark[s0.integrator], ls=ls,
                          mfc=colour[s0.integrator] if not s0.adaptive else "none")
    fig, axes = plt.subplots(2, len(present), figsize=(4.6 * len(present), 8.4), squeeze=False)
    for col, (group, title) in enumerate(present):
        names = [n for n, g in groups.items() if g == group]
        floor = max(ref_err[n] for n in names)
        for row, (cost, xlabel) in enumerate((("evals", "force evaluations per unit time"),
                                              ("wall", "wall s per unit time (numba, B = 1, 1 thread)"))):
            ax = axes[row, col]
            for fam in fams:
                xs, ys, blown = [], [], []
                for s in dict.fromkeys(p.setting for p in points if p.setting.family == fam):
                    mine = [p for p in points if p.setting == s and p.case in names]
                    if len(mine) != len(names):
                        continue
                    e = max(p.error for p in mine)
                    # A run that blew up stopped early: it is placed at what the setting
                    # costs where it runs through (its other cases).
                    through = [p for p in points if p.setting == s and math.isfinite(p.error)]
                    c_ = float(np.mean([getattr(p, cost) for p in (mine if math.isfinite(e) else through or mine)]))
                    (xs if math.isfinite(e) else blown).append(c_)
                    if math.isfinite(e):
                        ys.append(e)
                order = np.argsort(xs)
                if xs:
                    ax.loglog(np.array(xs)[order], np.array(ys)[order], ms=4, lw=1.1, **style[fam],
                              label=fam if (row, col) == (0, 0) else None)
                if blown:
                    ax.scatter(blown, [3.0] * len(blown), marker="x", color=style[fam]["color"], s=25)
            paper = [p for p in points if p.case in names and is_paper(p.setting)]
            if paper:
                px = float(np.mean([getattr(p, cost) for p in paper]))
                py = max(p.error for p in paper)
                ax.plot(px, py, marker="*", ms=16, mfc="none", mec="k", mew=1.5, ls="none",
                        label="paper: RK4 h = 0.001" if (row, col) == (0, 0) else None)
                ax.axhline(py, color="k", lw=0.6, ls=":")
                ax.axvline(px / 5, color="k", lw=0.6, ls="--")
            ax.axhspan(1e-17, floor, color="0.85", zorder=0)
            ax.set_ylim(max(1e-16, floor / 10), 10.0)
            ax.set_xlabel(xlabel)
            if col == 0:
                ax.set_ylabel("max error in x, v (t ≤ horizon)")
            ax.set_title(title, fontsize=10)
            ax.grid(True, which="both", alpha=0.25)
    fig.legend(loc="lower center", ncol=6, fontsize=8, frameon=False)
    fig.text(0.5, 0.985, "× at error 3: blow-up (status ≠ 0)   grey: below the reference's error   "
             "dotted: paper's error   dashed: 1/5 of the paper's cost", ha="center", va="top", fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 0.97))
    fig.savefig(path, dpi=110)
    print(f"\nwrote {path}")


# ----------------------------------------------------------------------------- main

def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer cases, steps and candidates (~2 min)")
    parser.add_argument("--horizon", type=int, default=None, help="short horizon, time units (default 10; quick 5)")
    parser.add_argument("--repeats", type=int, default=None, help="timed repeats per point (default 3; quick 1)")
    parser.add_argument("--fig", default="docs/figures/work_precision.png", help="where the plot goes")
    parser.add_argument("--no-long", action="store_true", help="skip the long-horizon comparison")
    args = parser.parse_args(argv)
    horizon = args.horizon or (5 if args.quick else 10)
    repeats = args.repeats or (1 if args.quick else 3)
    numba.set_num_threads(1)
    t_start = time.perf_counter()
    load_start = os.getloadavg()[0]
    print(f"work-precision study: horizon {horizon}, repeats {repeats}, {platform.processor() or platform.machine()}, "
          f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}")

    cases = short_cases(args.quick)
    checkpoints = np.arange(1, horizon + 1, dtype=float)
    refs, ref_err = {}, {}
    for c in tqdm(cases, desc="references (DOP853)"):
        k = build_kernel(Scene(damping=c.damping), "numpy")
        st = start_of(c, k)
        refs[c.name] = reference(k, st, c.a, c.f, checkpoints, REF_RTOL)
        ref_err[c.name] = float(np.abs(refs[c.name] - reference(k, st, c.a, c.f, checkpoints, FLOOR_RTOL)).max())

    # Compile once per damping law and mode, outside every timing.
    for damping in ("axial", "none"):
        for s in (Setting("rk4", 0.01), Setting("dopri5", 0.01, True)):
            k = build_kernel(s.scene(damping), "numba")
            k.advance(k.initial_state(1), 2, 1.0, 1.0)

    todo = [(s, c) for s in settings(args.quick) for c in cases if valid_on(s, c)]
    points = [measure(s, c, horizon, refs[c.name], repeats) for s, c in tqdm(todo, desc="short horizon")]
    print_all_points(points, cases)
    per_case = print_per_case(points, cases, ref_err)

    # One setting for every damped case: the worst case decides. The hard case lies far
    # outside the paper's range (a′ <= 8), so the same without it is shown too.
    damped = [c.name for c in cases if c.damping != "none"]
    easy = [n for n in damped if n != "hard"]
    rows = summarise(points, damped)
    rows_easy = summarise(points, easy)
    paper_row = next(r for r in rows if is_paper(r["setting"]))
    paper_easy = next(r for r in rows_easy if is_paper(r["setting"]))
    print_per_family(rows, paper_row, "gentle, paper's and hard cases")
    print_per_family(rows_easy, paper_easy, "gentle and paper's cases, without the hard one")
    best = next(r for r in rows if r["matches"])
    best_easy = next(r for r in rows_easy if r["matches"])
    best_wall = min((r for r in rows if r["matches"]), key=lambda r: r["wall"])
    ratio = paper_row["evals"] / best["evals"]
    # The same judged on the error at t = horizon alone (a single end-point error), to show
    # that the checkpoints do not decide the outcome.
    best_end = next(r for r in summarise(points, damped, "error_end") if r["matches"])
    print(f"\njudged at t = {horizon} only: cheapest match {best_end['setting'].label}, "
          f"{best_end['evals']:.0f} evals/unit (ratio {paper_row['evals'] / best_end['evals']:.2f})")
    worst_case = min(per_case, key=lambda c: paper_point(points, c).evals / per_case[c].evals)
    print(f"\npaper RK4 h = 0.001: {paper_row['evals']:.0f} evals/unit, {paper_row['wall'] * 1e3:.2f} ms/unit. "
          f"Cheapest setting at most as wrong on every damped case: {best['setting'].label}, {best['evals']:.0f} evals/unit "
          f"(ratio {ratio:.2f}; wall ratio {paper_row['wall'] / best['wall']:.2f}); in wall time: {best_wall['setting'].label} "
          f"(wall ratio {paper_row['wall'] / best_wall['wall']:.2f}). Without the hard case: {best_easy['setting'].label}, "
          f"ratio {paper_easy['evals'] / best_easy['evals']:.2f}. Per case the smallest ratio is on {worst_case}.")

    # Per member in a batch of 64 (one thread), the paper's cases with 8 seeds each: the
    # cost of a sweep, in which an adaptive member waits for the slowest of its chunk.
    paper_cases = [c for c in cases if c.group == "paper"]
    batch_settings = [paper_row["setting"], best["setting"], best_easy["setting"], best_wall["setting"]]
    batch_settings += [r["setting"] for r in rows_easy if r["matches"] and r["setting"].adaptive][:1]
    batch = {}
    print("\n### Cost per member at B = 64 (the paper's cases, 8 seeds each, one thread)\n")
    print("| setting | wall ms/unit/member at B = 64 | at B = 1 (mean over the damped cases) |")
    print("|---|---|---|")
    for s in dict.fromkeys(batch_settings):
        batch[s.label] = batch_wall(s, paper_cases, horizon)
        b1 = next(r for r in rows if r["setting"] == s)["wall"]
        print(f"| {s.label} | {batch[s.label] * 1e3:.3f} | {b1 * 1e3:.3f} |")

    protocols = {"case-run default": CaseRun(transient=60.0, window=60.0) if args.quick else CaseRun()}
    if not args.quick:
        # the protocol of docs/REPRODUCTION.md (drop_env.analysis.reproduce)
        protocols["reproduction"] = CaseRun(transient=300.0, window=150.0, sample_every=0.02)
    long = {}
    if not args.no_long:
        for name, run in protocols.items():
            cand = long_candidates(args.quick, run.sample_every, [best["setting"], best_easy["setting"]])
            with tqdm(total=len(cand), desc=f"long horizon, {name} protocol") as bar:
                long[name] = long_horizon(run, cand, bar)
            print_long_table(long[name], run, name)
    recommended = recommend(long, points)
    seeds = []
    if recommended and not args.quick:
        picked = list(dict.fromkeys(recommended.pop("_settings")))
        with tqdm(total=len(protocols) * 2 * (1 + len(picked)), desc="long horizon, other seeds") as bar:
            seeds = seed_check(protocols, picked, (1, 2), bar)
        print("\n### Long horizon from other perturbation seeds: cases unchanged against the paper's setting\n")
        print("| protocol | seed | setting | class | lobes | peak | all unchanged | max Δ confidence |")
        print("|---|---|---|---|---|---|---|---|")
        for r in seeds:
            print(f"| {r['protocol']} | {r['seed']} | {r['setting'].label} | {sum(r['class'])} | {sum(r['lobes'])} | "
                  f"{sum(r['peak'])} | {'yes' if r['all'] else 'no'} | {r['d_conf']:.2f} |")
    elif recommended:
        recommended.pop("_settings")

    plot(points, cases, ref_err, args.fig)
    minutes = (time.perf_counter() - t_start) / 60
    print(f"\ntotal {minutes:.1f} min")
    summary = {
        "paper_rk4_cost": round(paper_row["evals"], 1),
        "best_equal_accuracy_cost": round(best["evals"], 1),
        "cost_ratio": round(ratio, 3),
        "cost_measure": "force evaluations per unit time (mean over the damped cases); a setting must be at most "
                        "as wrong as the paper's RK4 h = 0.001 on every damped case",
        "best_equal_accuracy_setting": best["setting"].label,
        "goal_one_fifth_met": ratio >= 5.0,
        "paper_rk4_wall_ms_per_unit": round(paper_row["wall"] * 1e3, 4),
        "best_equal_accuracy_wall_ms_per_unit": round(best["wall"] * 1e3, 4),
        "wall_ratio": round(paper_row["wall"] / best["wall"], 3),
        "best_wall_setting": best_wall["setting"].label,
        "best_wall_ratio": round(paper_row["wall"] / best_wall["wall"], 3),
        "at_horizon_only": {"setting": best_end["setting"].label,
                            "cost_ratio": round(paper_row["evals"] / best_end["evals"], 3)},
        "without_hard_case": {"setting": best_easy["setting"].label, "evals": round(best_easy["evals"], 1),
                              "cost_ratio": round(paper_easy["evals"] / best_easy["evals"], 3),
                              "wall_ratio": round(paper_easy["wall"] / best_easy["wall"], 3)},
        "batch64_wall_ms_per_unit_member": {k: round(v * 1e3, 4) for k, v in batch.items()},
        "per_case": {c: {"paper_error": paper_point(points, c).error, "reference_error": ref_err[c],
                         "cheapest_match": per_case[c].setting.label, "cheapest_match_evals": round(per_case[c].evals, 1),
                         "cost_ratio": round(paper_point(points, c).evals / per_case[c].evals, 3)} for c in per_case},
        "long_horizon": {name: {"protocol": {"transient": protocols[name].transient, "window": protocols[name].window,
                                             "sample_every": protocols[name].sample_every},
                                "unchanged_class_lobes_peak": {r["setting"].label: [sum(r["class"]), sum(r["lobes"]), sum(r["peak"])]
                                                               for r in rows_},
                                "all_unchanged_at_equal_sampling": {r["setting"].label: r["all_same_sampling"] for r in rows_}}
                         for name, rows_ in long.items()},
        "recommended": recommended,
        "other_seeds_unchanged": {f"{r['protocol']}, seed {r['seed']}, {r['setting'].label}": r["all"] for r in seeds},
        "horizon": horizon,
        "minutes": round(minutes, 2),
        "load_average_at_start_and_end": [round(load_start, 2), round(os.getloadavg()[0], 2)],
    }
    print(json.dumps(summary))


def _unchanged_everywhere(long: dict, setting: Setting) -> bool | None:
    """Whether ``setting`` left every derived result unchanged under every protocol run
    (None where it was not run under all of them)."""
    rs = [next((r for r in rows if r["setting"] == setting), None) for rows in long.values()]
    return None if any(r is None for r in rs) else all(r["all"] for r in rs)


def _cost(long: dict, setting: Setting, key: str) -> float:
    """Mean over the protocols of a candidate's cost ``key`` (evals or wall)."""
    return float(np.mean([next(r[key] for r in rows if r["setting"] == setting) for rows in long.values()]))


def recommend(long: dict, points: list[Point]) -> dict | None:
    """Two readings of "the cheapest setting that leaves each derived result unchanged".

    cheapest: the cheapest candidate whose class, lobes and peak are unchanged on every
    case under every protocol.
    with margin (the one to make a default): a fixed-step candidate as above whose method,
    run at the next tested step at least 1.5× larger, still leaves every result unchanged,
    and which runs every short-horizon case (the hard one included) without a blow-up at
    both steps: one step of safety against what was not tested (other forcing points,
    seeds, windows), since a default is used far from the paper's eight points.
    """
    if not long:
        return None
    first = next(iter(long.values()))
    paper = first[0]["setting"]
    pool = [r["setting"] for r in first if r["role"] != "paper" and _unchanged_everywhere(long, r["setting"])]
    if not pool:
        print("\nno candidate leaves every derived result unchanged")
        return None

    def blows_up(s: Setting) -> bool | None:
        mine = [p for p in points if p.setting.integrator == s.integrator and not p.setting.adaptive
                and math.isclose(p.setting.dt, s.dt)]
        return None if not mine else any(not math.isfinite(p.error) for p in mine)

    def margin_ok(s: Setting) -> bool:
        if s.adaptive or blows_up(s) is not False:
            return False
        coarser = sorted((r["setting"] for r in first if r["setting"].integrator == s.integrator
                          and not r["setting"].adaptive and r["setting"].dt >= 1.5 * s.dt), key=lambda x: x.dt)
        return bool(coarser) and _unchanged_everywhere(long, coarser[0]) is True and blows_up(coarser[0]) is False

    def entry(s: Setting) -> dict:
        return {"setting": s.label, "evals_per_unit": round(_cost(long, s, "evals"), 1),
                "cost_ratio": round(_cost(long, paper, "evals") / _cost(long, s, "evals"), 2),
                "wall_ratio": round(_cost(long, paper, "wall") / _cost(long, s, "wall"), 2)}

    cheapest = min(pool, key=lambda s: _cost(long, s, "evals"))
    safe = [s for s in pool if margin_ok(s)]
    default = min(safe, key=lambda s: _cost(long, s, "evals")) if safe else None
    out = {"cheapest": entry(cheapest), "with_margin": entry(default) if default else None}
    for name, e in out.items():
        if e:
            print(f"\n{name.replace('_', ' ')}: {e['setting']}, {e['evals_per_unit']:.0f} evals/unit "
                  f"({e['cost_ratio']}× fewer than the paper's; kernel wall {e['wall_ratio']}× less), every derived "
                  f"result unchanged under {', '.join(long)}")
    out["_settings"] = [cheapest] + ([default] if default else [])
    return out


def seed_check(protocols: dict, settings_: list[Setting], seeds, bar) -> list[dict]:
    """The paper's setting and ``settings_`` from other perturbation seeds: whether the
    agreement holds from starts the candidates were not picked on."""
    rows = []
    for name, run in protocols.items():
        for seed in seeds:
            cand = [("paper", Setting(*PAPER))] + [("candidate", s) for s in settings_]
            for r in long_horizon(replace(run, seed=seed), cand, bar)[1:]:
                rows.append({"protocol": name, "seed": seed, **r})
    return rows


if __name__ == "__main__":
    main()
