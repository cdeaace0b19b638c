"""The seeded, bounded hypothesis profile of the property tests (imported by tests/test_properties_*.py).

``derandomize=True`` draws the same examples on every run (no flaky CI, no
example database written into the tree); ``max_examples`` is kept small so
that all property tests together add only seconds to the suite; no deadline,
because timing on a shared machine must not fail a test.
"""

from hypothesis import HealthCheck, settings

settings.register_profile(
    "edmps",
    derandomize=True,
    database=None,
    deadline=None,
    max_examples=60,
    print_blob=False,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("edmps")

#: For properties that fit or write models (a few ms each).
SLOW = settings(max_examples=15)
