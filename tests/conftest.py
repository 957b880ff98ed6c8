"""Shared test settings: a fixed, bounded hypothesis profile so that CI runs the same examples every time."""

import os

from hypothesis import HealthCheck, settings

# every test runs the compiled kernels, as before they had a Python tier; tests/test_tiers.py runs both
os.environ.setdefault("CRAWLER_ENV_INTERPRET_SECONDS", "0")

settings.register_profile(
    "ci",
    max_examples=20,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
settings.register_profile("explore", max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
