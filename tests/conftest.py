"""Suite-wide settings.

Tests marked ``ros`` run separate processes over real DDS on a 2-core machine; under load a
discovery or delivery can miss its timeout once. They are re-run once (pytest-rerunfailures),
so a persistent failure still fails and a re-run is reported as such in the summary ("R").
"""

import pytest


def pytest_collection_modifyitems(config, items):
    for item in items:
        if item.get_closest_marker("ros") is not None:
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=2))
