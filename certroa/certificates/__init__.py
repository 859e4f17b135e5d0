"""Lyapunov certificates: candidates (quadratic, neural), the sound verifier, SEP neighbourhood, level sets."""

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.certificates.cell_test import PRODUCTION, SoundCellTest
from certroa.certificates.certificate import (
    certificate_region,
    certify_quadratic,
    pull_back_quadratic,
    push_exclusion,
)
from certroa.certificates.levels import LevelResult, largest_level, level_on_sphere_lower_bound
from certroa.certificates.lqr import lqr_matrix
from certroa.certificates.optimised import optimise_quadratic
from certroa.certificates.quadratic_candidate import QuadraticCandidate
from certroa.certificates.sep_neighbourhood import sep_neighbourhood
from certroa.certificates.verifier import Verdict, verify_level
from certroa.settings import CertificateSettings, VerifierSettings

__all__ = ["Candidate", "CellBounds", "QuadraticCandidate", "Verdict", "VerifierSettings", "verify_level",
           "SoundCellTest", "PRODUCTION", "largest_level", "level_on_sphere_lower_bound", "LevelResult",
           "sep_neighbourhood", "lqr_matrix", "optimise_quadratic", "certify_quadratic", "certificate_region",
           "push_exclusion", "pull_back_quadratic", "CertificateSettings"]
