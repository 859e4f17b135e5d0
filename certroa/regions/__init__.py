"""Regions: the common currency of every method (`contains(X)`, kind, status, evidence, save/load)."""

from certroa.regions.base import KINDS, STATUSES, Region, load_region, register
from certroa.regions.shapes import Ball, Box, QuadraticSublevel, Union

__all__ = ["Region", "load_region", "register", "KINDS", "STATUSES", "Ball", "Box", "QuadraticSublevel", "Union"]
