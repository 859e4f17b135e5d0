"""Stage settings (layer 0): one module per stage, each a frozen dataclass built and checked by `Settings.from_table`.

`certroa.load_case` builds every table of a case file into a `CaseSettings` (`System.settings`), so a mistake in
any table is reported when the case is loaded, before any stage runs.  Nothing here imports a stage.
"""

from certroa.settings.base import Settings, ranged
from certroa.settings.case import CaseSettings
from certroa.settings.certificate import MAX_CELLS, CertificateSettings, VerifierSettings
from certroa.settings.evaluation import EvaluationSettings
from certroa.settings.expansion import ExpansionSettings
from certroa.settings.expression import ExpressionSettings
from certroa.settings.neural import NeuralSettings
from certroa.settings.oracle import OracleSettings
from certroa.settings.paper import PaperSettings
from certroa.settings.pipeline import METHODS, PipelineSettings
from certroa.settings.sos import SOSSettings

__all__ = ["Settings", "ranged", "CaseSettings", "CertificateSettings", "VerifierSettings", "MAX_CELLS",
           "EvaluationSettings", "ExpansionSettings", "ExpressionSettings", "SOSSettings", "NeuralSettings",
           "OracleSettings", "PaperSettings", "PipelineSettings", "METHODS"]
