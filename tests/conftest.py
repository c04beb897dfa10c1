import os
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")


#: Doctests that take seconds (a doctest cannot carry a marker): left out of the quick loop too.
SLOW_DOCTESTS = frozenset(
    {
        "labkit.vision.calibration.calibrate_intrinsics",  # rendering and detecting 4 checkerboards
    }
)


def pytest_collection_modifyitems(config, items):
    """The notebooks under nbval (a kernel each, some start the simulator), the fuzz suite
    (thousands of hostile inputs) and :data:`SLOW_DOCTESTS` are ``slow``: left out of the quick
    loop, ``pytest -m "not slow"``."""
    import pytest

    fuzz = Path(__file__).parent / "fuzz"
    for item in items:
        if (
            item.path.suffix == ".ipynb"
            or item.path.is_relative_to(fuzz)
            or (isinstance(item, pytest.DoctestItem) and item.name in SLOW_DOCTESTS)
        ):
            item.add_marker(pytest.mark.slow)
