"""Closed-form IK for every arm of the paper's family (placeholder: detection comes next)."""

from __future__ import annotations


def detect(arm):
    """The closed-form solver for ``arm`` if its table has the paper's structure, else None."""
    return None


def why_not(arm) -> str:
    """Why ``arm`` has no closed form, in a few words."""
    return "its table does not have the paper's structure"
