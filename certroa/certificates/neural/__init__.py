"""Neural Lyapunov certificate: `V(x) = ||phi(x) - phi(0)||^2 + eps ||x||^2`, trained on a ball, verified by the
shared verifier with rigorous interval bounds through the network, returned as a `NeuralSublevel` region."""

from certroa.certificates.neural.candidate import NeuralCandidate
from certroa.certificates.neural.certify import certify_neural
from certroa.certificates.neural.network import LyapunovNet, NetworkArrays
from certroa.certificates.neural.region import NeuralSublevel
from certroa.certificates.neural.train import Trainer
from certroa.settings import NeuralSettings

__all__ = ["NeuralCandidate", "certify_neural", "LyapunovNet", "NetworkArrays", "NeuralSublevel", "NeuralSettings",
           "Trainer"]
