"""Oracle: batched time-domain simulation labels (paper eq. oracle), trajectory inheritance, executors,
ground-truth maps.  `SimulationOracle` integrates the system's own ODE; `FunctionOracle` puts any external
simulator behind the same `label` call."""

from certroa.oracle.base import Oracle
from certroa.oracle.executors import dask_executor
from certroa.oracle.function import FunctionOracle, label_trajectory
from certroa.oracle.result import REASONS, OracleResult
from certroa.oracle.simulation import SimulationOracle
from certroa.oracle.truth import box_samples, slice_grid, truth_box, truth_slice
from certroa.settings import OracleSettings

__all__ = ["Oracle", "SimulationOracle", "FunctionOracle", "OracleSettings", "OracleResult", "REASONS",
           "label_trajectory", "dask_executor", "slice_grid", "box_samples", "truth_slice", "truth_box"]
