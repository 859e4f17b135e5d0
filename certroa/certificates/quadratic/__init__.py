"""Quadratic certificates `V(x) = x^T P x`: the candidate with rigorous cell bounds, the LQR (python-control) and
SDP-optimised (cvxpy + clarabel) proposals, the largest verified level as a Region, and proofs in linearly
changed coordinates."""

from certroa.certificates.quadratic.candidate import QuadraticCandidate
from certroa.certificates.quadratic.certify import certificate_region, certify_quadratic, level_inside
from certroa.certificates.quadratic.coordinates import pull_back_quadratic, pulled_back_region, push_exclusion
from certroa.certificates.quadratic.lqr import lqr_matrix
from certroa.certificates.quadratic.optimised import optimise_quadratic, sampled_level

__all__ = ["QuadraticCandidate", "certify_quadratic", "certificate_region", "level_inside", "push_exclusion",
           "pull_back_quadratic", "pulled_back_region", "lqr_matrix", "optimise_quadratic", "sampled_level"]
