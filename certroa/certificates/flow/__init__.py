"""Flow certificates: boxes of initial states proven in the ROA by validated integration into a verified set K."""

from certroa.certificates.flow.certify import certify_flow
from certroa.certificates.flow.integrate import REASONS, FlowOutcome, integrate
from certroa.certificates.flow.lohner import LohnerSet
from certroa.certificates.flow.region import FlowCertified
from certroa.certificates.flow.step import TaylorStep
from certroa.certificates.flow.step2 import SecondOrderStep, make_step
from certroa.certificates.flow.targets import TargetSet, require_verified, targets_of
from certroa.certificates.flow.taylor import TaylorTapes
from certroa.settings.flow import FlowSettings

__all__ = ["certify_flow", "FlowCertified", "FlowSettings", "TaylorTapes", "TaylorStep", "SecondOrderStep", "make_step",
           "LohnerSet", "integrate",
           "FlowOutcome", "REASONS", "TargetSet", "require_verified", "targets_of"]
