"""SOS baseline: exact polynomial recasting, expanding-interior SOS proposal (cvxpy + clarabel), sound verification."""

from certroa.certificates.sos.certify import certify_sos, poly_to_casadi, propose_sos
from certroa.certificates.sos.recast import Recast, recast
from certroa.settings.sos import SOSSettings

__all__ = ["certify_sos", "propose_sos", "poly_to_casadi", "recast", "Recast", "SOSSettings"]
