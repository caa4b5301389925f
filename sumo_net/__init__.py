"""Road networks for the co-simulation, built with SUMO's netconvert."""
from .build import EGO_EDGE, LAYOUTS, LEFT_EDGE, LEFT_LANE_INDEX, build_network, cache_dir

__all__ = ["EGO_EDGE", "LAYOUTS", "LEFT_EDGE", "LEFT_LANE_INDEX", "build_network", "cache_dir"]
