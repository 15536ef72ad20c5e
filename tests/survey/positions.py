"""Distances between the survey's positions and the truth's, for the survey tests."""

from humps_sim.core import drive_sim as ds


def metres_apart(a, b):
    """Distance [m] between two positions given as dicts of latitude_deg, longitude_deg."""
    return float(ds.metres_between(a["latitude_deg"], a["longitude_deg"], b["latitude_deg"],
                                   b["longitude_deg"]))
