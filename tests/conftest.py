import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_collection_modifyitems(config, items):
    """The notebooks under nbval (a kernel each, some start the simulator) and the fuzz suite
    (thousands of hostile inputs) are ``slow``: left out of the quick loop,
    ``pytest -m "not slow"``."""
    import pytest

    fuzz = Path(__file__).parent / "fuzz"
    for item in items:
        if item.path.suffix == ".ipynb" or item.path.is_relative_to(fuzz):
            item.add_marker(pytest.mark.slow)
