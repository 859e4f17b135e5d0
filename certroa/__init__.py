"""certroa: certified and probabilistically expanded regions of attraction of GFM inverter networks."""

# Every module that defines a Region type is imported here, so `load_region` reads any saved region.
import certroa.active.readout  # noqa: F401  (LCBReadout)
import certroa.certificates.neural.region  # noqa: F401  (NeuralSublevel)
from certroa.errors import CertroaError
from certroa.regions import Region, load_region
from certroa.systems import System, load_case
from certroa.version import __version__

__all__ = ["System", "load_case", "Region", "load_region", "CertroaError", "__version__"]
