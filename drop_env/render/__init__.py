"""Rendering, outside the physics: network drawings and the simulator's figures.
matplotlib is imported only inside the drawing functions."""
from .network_plot import NetworkArtists, draw_network, network_rgb, strains

__all__ = ["draw_network", "network_rgb", "NetworkArtists", "strains"]
