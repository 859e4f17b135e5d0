"""Shared data of the ANDES cross-check tests: the paper cases, a user case, and 20 states per case."""

from pathlib import Path

import numpy as np
import pytest

import certroa
from certroa.oracle import SimulationOracle

USER_CASE = Path(__file__).parents[1] / "data" / "andes_user_case.toml"
CASES = ("case1", "case2", "case3", "user")


def load(name):
    return certroa.load_case(USER_CASE if name == "user" else name)


@pytest.fixture(scope="session")
def andes_systems():
    return {name: load(name) for name in CASES}


def stable_and_unstable(system, k=10, seed=0):
    """`k` stable then `k` unstable states by certroa's oracle (T_max, no safe region), drawn uniformly from the
    window and from its half (Case III is stable on only 6 % of its window), in seeded draw order."""
    w = system.evaluation.window
    rng = np.random.default_rng(seed)
    X = np.concatenate([rng.uniform(-w, w, (150, system.n)), rng.uniform(-w / 2, w / 2, (150, system.n))])
    X = X[rng.permutation(len(X))]
    labels = SimulationOracle(system).label(X).labels
    stable, unstable = np.flatnonzero(labels == 1)[:k], np.flatnonzero(labels == 0)[:k]
    assert stable.size == k and unstable.size == k, f"{system.name}: too few stable or unstable candidates"
    return X[np.concatenate([stable, unstable])], labels[np.concatenate([stable, unstable])]


@pytest.fixture(scope="session")
def crosscheck_states(andes_systems):
    return {name: stable_and_unstable(s) for name, s in andes_systems.items()}
