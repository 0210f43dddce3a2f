"""Shared test settings: the hypothesis profiles.

``ci`` (what `make test` uses): no deadline, since the machine is shared, and derandomised, so a
submission's CI run sees the same examples as its author. ``dev`` draws new examples every run to
keep finding new failures: ``HYPOTHESIS_PROFILE=dev pytest``.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile("ci", deadline=None, max_examples=100, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("dev", deadline=None, max_examples=30)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))
