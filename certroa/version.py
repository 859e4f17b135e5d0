"""The package version, at layer 0 so that any module may report it."""

__version__ = "0.1.0"
