"""Shared fixtures: the paper cases, loaded once per session."""

import numpy as np
import pytest
import torch

import certroa

torch.set_num_threads(1)
CASES = ("case1", "case2", "case3")


@pytest.fixture(scope="session", params=CASES)
def case(request):
    return certroa.load_case(request.param)


@pytest.fixture(scope="session")
def cases():
    return {name: certroa.load_case(name) for name in CASES}


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
