"""certroa: certified and probabilistically expanded regions of attraction of GFM inverter networks."""

# Every module that defines a Region type is imported here, so `load_region` reads any saved region.
import certroa.active.readout  # noqa: F401  (LCBReadout)
import certroa.certificates.expression.region  # noqa: F401  (ExpressionSublevel)
import certroa.certificates.neural.region  # noqa: F401  (NeuralSublevel)
import certroa.export.importer  # noqa: F401  (ExportedRegion)
from certroa.errors import CertroaError
from certroa.export import load_export
from certroa.regions import Region, load_region
from certroa.systems import System, load_case
from certroa.version import __version__

__all__ = ["System", "load_case", "Region", "load_region", "load_export", "CertroaError", "verify", "__version__"]


def verify(system, V, level=None, domain=None, settings=None, **kwargs):
    """Check a user's Lyapunov function V with the sound verifier: verified / refuted / inconclusive.

    See `certroa.certificates.expression.verify_expression` (V: CasADi SX expression of `system.x_sym`, a callable,
    or a formula string over x1..xn; `level=None` searches the largest provable level; `domain` the box D)."""
    from certroa.certificates.expression import verify_expression

    return verify_expression(system, V, level=level, domain=domain, settings=settings, **kwargs)
