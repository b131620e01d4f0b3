"""Hypothesis profiles for the whole suite (registered before any test module is imported).

- ``deterministic`` (the default: ``make test`` and CI): a fixed seed per test (``derandomize``)
  and no example database, so the same commit draws the same examples on every machine and run.
- ``fuzz`` (``make fuzz``): random seeds (``--hypothesis-seed`` picks one) and 10x the examples
  of each test, for use before a release.

Tests size their example counts with :func:`examples`-style scaling: ``n * scale()``, where the
deterministic profile's scale is 1.
"""

from __future__ import annotations

import os

# One BLAS/OpenMP thread per process: `make test` runs two pytest workers on two cores, and two
# threads each would oversubscribe them (OpenMP and OpenBLAS spin while they wait). Set before any
# test module imports numpy or torch; subprocesses (make, i2sl, loky workers) inherit it.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from hypothesis import HealthCheck, settings  # noqa: E402

BASE_EXAMPLES = 100  # a test's ``max_examples=n`` is n at this base; the fuzz profile has 10x

_COMMON = {"deadline": None, "database": None, "print_blob": True,
           "suppress_health_check": [HealthCheck.too_slow]}
settings.register_profile("deterministic", max_examples=BASE_EXAMPLES, derandomize=True, **_COMMON)
settings.register_profile("fuzz", max_examples=10 * BASE_EXAMPLES, derandomize=False, **_COMMON)
settings.load_profile("deterministic")  # `--hypothesis-profile=fuzz` replaces it at configure time


def pytest_collection_modifyitems(config, items) -> None:  # noqa: ANN001
    """Run the ``slow`` tests first (stable order otherwise).

    Under pytest-xdist (``make test``: both cores) the long end-to-end tests then start while the
    many short ones fill the other core, instead of one long test running alone at the end.
    Every worker sorts the same collection the same way, as xdist requires.
    """
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
