"""Probabilistic expansion (paper stage B/C): GP surrogate, UGFS frontier search, LCB readout.

`expand(system, core, oracle, ExpansionSettings(...))` grows a verified core with oracle queries and
returns an `ExpansionResult` whose `readout` is an `LCBReadout` Region (kind `probabilistic`).
"""

from certroa.active.dataset import LabelledData
from certroa.active.loop import ExpansionResult, build_readout, expand
from certroa.active.posterior import GPPosterior
from certroa.active.readout import LCBReadout, certify_slice
from certroa.active.surrogate import GPSurrogate
from certroa.active.ugfs import bandwidth, frontier_search, information, project_radial, rank_weights, select_diverse
from certroa.settings import ExpansionSettings

__all__ = ["expand", "ExpansionResult", "ExpansionSettings", "GPSurrogate", "GPPosterior", "LCBReadout",
           "certify_slice", "build_readout", "LabelledData", "frontier_search", "information", "rank_weights",
           "bandwidth", "project_radial", "select_diverse"]
