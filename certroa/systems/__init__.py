"""Models: one CasADi expression per system, evaluated by numpy, torch and interval backends."""

from certroa.systems.case_file import builtin_cases, from_dict, load_case, load_recorded
from certroa.systems.generic import from_equations, generic
from certroa.systems.kron import Bus
from certroa.systems.network import Line, Unit, network
from certroa.systems.ring import ring_case, ring_network
from certroa.systems.smib import smib
from certroa.systems.system import EvaluationSettings, System
from certroa.systems.transform import linear_change

__all__ = ["System", "EvaluationSettings", "load_case", "load_recorded", "from_dict", "builtin_cases", "smib",
           "network", "Unit", "Line", "Bus", "generic", "from_equations", "linear_change",
           "ring_network", "ring_case"]
