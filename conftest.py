"""Doctest namespace shared by the three packages: ``np``, ``ct``, the
packages themselves and the case study ``hfv``, as the docstring examples use them; hypothesis runs
derandomised, so the suite draws the same examples on every run."""

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use('Agg')
settings.register_profile('deterministic', derandomize=True, deadline=None,
                          database=None)
settings.load_profile('deterministic')


@pytest.fixture(autouse=True)
def _doctest_names(doctest_namespace):
    import control as ct
    import numpy as np

    import design
    import ftc
    import fuzzyt2
    from ftc import hfv
    doctest_namespace.update(np=np, ct=ct, fuzzyt2=fuzzyt2, design=design,
                             ftc=ftc, hfv=hfv)
