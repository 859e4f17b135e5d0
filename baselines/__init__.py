"""Compared methods, one module each, on certroa's public API; `python -m baselines.run_all` prints them all."""
