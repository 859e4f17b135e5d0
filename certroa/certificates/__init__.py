"""Lyapunov certificates: candidates (quadratic, neural), the sound verifier, SEP neighbourhood, level sets."""

from certroa.certificates.sep_neighbourhood import sep_neighbourhood

__all__ = ["sep_neighbourhood"]
