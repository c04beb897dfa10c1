"""Where the kit's assets (URDF, meshes, images) live, from a wheel or from a source checkout.

A wheel carries them inside the package (``labkit/assets``, see pyproject.toml); an editable
install reads them from the repository's top-level ``assets/``.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def assets_dir() -> Path:
    """The directory holding the kit's assets.

    >>> (assets_dir() / "arm").is_dir()
    True
    """
    for candidate in (_PACKAGE_DIR / "assets", _PACKAGE_DIR.parent / "assets"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        "labkit's assets are missing: reinstall the kit (pip install -e .) from a full checkout"
    )


def asset_path(*parts: str) -> Path:
    """Path of one asset, e.g. ``asset_path("arm", "seed_arm.urdf")``."""
    return assets_dir().joinpath(*parts)
