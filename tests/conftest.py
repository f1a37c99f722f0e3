"""Tests marked ``slow`` run only when asked for (``pytest -m slow``, or any
``-m`` expression naming ``slow``); the default (CI) run skips them."""
import pytest


def pytest_collection_modifyitems(config, items):
    if "slow" in (config.getoption("markexpr") or ""):
        return
    skip = pytest.mark.skip(reason="slow: run with -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
