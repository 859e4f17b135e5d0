"""Probabilistic expansion (paper stage B/C): GP surrogate, frontier search (n-D batch or UGFS), LCB readout.

`expand(system, core, oracle, ExpansionSettings(...))` grows a verified core with oracle queries and
returns an `ExpansionResult` whose `readout` is an `LCBReadout` Region (kind `probabilistic`).
`ExpansionSettings.paper()` is the paper's method as written.
"""

from certroa.active.acquisition import frontier_batch
from certroa.active.dataset import LabelledData
from certroa.active.loop import ExpansionResult, build_readout, expand, measure
from certroa.active.posterior import GPPosterior
from certroa.active.readout import LCBReadout, certify_points_radial, core_exit
from certroa.active.surrogate import GPSurrogate
from certroa.active.ugfs import bandwidth, frontier_search, information, project_radial, rank_weights, select_diverse
from certroa.settings import ExpansionSettings

__all__ = ["expand", "ExpansionResult", "ExpansionSettings", "GPSurrogate", "GPPosterior", "LCBReadout",
           "certify_points_radial", "core_exit", "build_readout", "measure", "LabelledData", "frontier_batch",
           "frontier_search", "information", "rank_weights", "bandwidth", "project_radial", "select_diverse"]
