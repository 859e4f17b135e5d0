"""certroa: certified and probabilistically expanded regions of attraction of GFM inverter networks."""

from certroa.errors import CertroaError
from certroa.regions import Region, load_region
from certroa.systems import System, load_case

__version__ = "0.1.0"
__all__ = ["System", "load_case", "Region", "load_region", "CertroaError", "__version__"]
