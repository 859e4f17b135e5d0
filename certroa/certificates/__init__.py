"""Lyapunov certificates: the candidate contract, the shared cells and the sound verifier, level sets, the SEP
neighbourhood; one subpackage per kind of certificate (`quadratic/`, `neural/`)."""

from certroa.certificates.candidate import Candidate, CellBounds
from certroa.certificates.cell_test import PRODUCTION, SoundCellTest
from certroa.certificates.levels import LevelResult, largest_level, level_on_sphere_lower_bound
from certroa.certificates.quadratic import (
    QuadraticCandidate,
    certificate_region,
    certify_quadratic,
    lqr_matrix,
    optimise_quadratic,
    pull_back_quadratic,
    pulled_back_region,
    push_exclusion,
)
from certroa.certificates.sep_neighbourhood import sep_neighbourhood
from certroa.certificates.verifier import Verdict, verify_level
from certroa.settings import CertificateSettings, VerifierSettings

__all__ = ["Candidate", "CellBounds", "QuadraticCandidate", "Verdict", "VerifierSettings", "verify_level",
           "SoundCellTest", "PRODUCTION", "largest_level", "level_on_sphere_lower_bound", "LevelResult",
           "sep_neighbourhood", "lqr_matrix", "optimise_quadratic", "certify_quadratic", "certificate_region",
           "push_exclusion", "pull_back_quadratic", "pulled_back_region", "CertificateSettings"]
