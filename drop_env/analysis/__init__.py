"""Analyses of network runs: observables, spectra, locking ratios, shape classes, maps."""
from .observables import PolygonModes, angles, layer_mean_radius, polygon_modes, radii, tangential_displacement

__all__ = ["PolygonModes", "angles", "layer_mean_radius", "polygon_modes", "radii", "tangential_displacement"]
