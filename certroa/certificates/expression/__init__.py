"""Check any user's Lyapunov function: a candidate from a CasADi expression / formula, its region, `verify`."""

from certroa.certificates.expression.candidate import ExpressionCandidate
from certroa.certificates.expression.region import ExpressionSublevel
from certroa.certificates.expression.source import as_expression
from certroa.certificates.expression.verify import VerifyResult, resolve_domain, verify_expression
from certroa.settings.expression import ExpressionSettings

__all__ = ["ExpressionCandidate", "ExpressionSublevel", "ExpressionSettings", "VerifyResult", "verify_expression",
           "resolve_domain", "as_expression"]
