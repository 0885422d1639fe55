"""Analyses of network runs: observables, spectra, locking ratios, shape classes, maps."""
from .case_runs import CaseResult, CaseRun, run_cases
from .locking import KINDS, Locking, LockingParams, classify_locking
from .modes import Modes, linear_modes, write_modes
from ..observables import PolygonModes, angles, layer_mean_radius, polygon_modes, radii, tangential_displacement
from .paper_cases import PAPER_CASES, PaperCase
from .regime_map import RegimeMap, Sweep, plot_regime_map, sweep_regimes
from .return_map import ReturnMap, return_map, successive_maxima
from .shapes import InvertedPolygons, Symmetry, inverted_polygons, is_symmetric, quadrant_counts, symmetry_of_run
from .spectra import Spectrum, dominant_frequency, peaks, spectrum
from .tongue_report import summarize as summarize_tongues, write_tongue_report
from .tongue_steps import step_agreement
from .tongues import TongueMap, TongueProtocol, grid_cells, load_tongue_map, run_cells, tongue_map, tongue_scene

__all__ = [
    "PolygonModes", "angles", "layer_mean_radius", "polygon_modes", "radii", "tangential_displacement",
    "Spectrum", "spectrum", "peaks", "dominant_frequency", "ReturnMap", "return_map", "successive_maxima",
    "KINDS", "Locking", "LockingParams", "classify_locking",
    "InvertedPolygons", "Symmetry", "inverted_polygons", "is_symmetric", "quadrant_counts", "symmetry_of_run",
    "PAPER_CASES", "PaperCase", "CaseRun", "CaseResult", "run_cases",
    "RegimeMap", "Sweep", "sweep_regimes", "plot_regime_map",
    "Modes", "linear_modes", "write_modes",
    "TongueMap", "TongueProtocol", "tongue_map", "tongue_scene", "grid_cells", "run_cells", "load_tongue_map",
    "summarize_tongues", "write_tongue_report", "step_agreement",
]
