"""The mobile platform in the greenhouse rows (section 1.2's mobile platform process).

=====================  ==========================================================================
:mod:`.layout`         the greenhouse's drawing (:class:`RowLayout`), a seeded scene
                       (:func:`sample_row_scene`), the survey route and the true occupancy
                       (no PyBullet)
:mod:`.world`          :class:`RowWorld` (the ground truth: the rows, the base, the lidar's rays)
                       and :class:`RowIO` (the controller's only window: wheels, encoders, lidar)
:mod:`.runs`           the mapping drive (:func:`run_mapping`) and the localisation drive
                       (:func:`run_localisation`), scored against the truth
:mod:`.harvest`        the row harvest: :class:`RowCoordinator` (drive, look, plan the stops,
                       stop, pick, move on) and :func:`run_row` (scored: :class:`RowResult`)
:mod:`.harvest_world`  :class:`HarvestWorld`: people who walk round the base, the footprint's
                       contacts (the truth side of the harvest)
:mod:`.picking`        :class:`RowPicker`: the greenhouse scenario's picking pipeline at a stop
:mod:`.record`         :class:`RowRecorder`: ``labkit row --record`` for ``labkit view --replay``
=====================  ==========================================================================

Names load on first use, so importing this package does not start PyBullet.
"""

import importlib

_EXPORTS = {
    "RowLayout": "layout",
    "DEFAULT_ROWS": "layout",
    "RowScene": "layout",
    "sample_row_scene": "layout",
    "survey_route": "layout",
    "true_occupancy": "layout",
    "RowWorld": "world",
    "RowIO": "world",
    "WheelModel": "world",
    "run_mapping": "runs",
    "run_localisation": "runs",
    "MappingResult": "runs",
    "LocalisationResult": "runs",
    "run_row": "harvest",
    "RowResult": "harvest",
    "RowCoordinator": "harvest",
    "HarvestWorld": "harvest_world",
    "RowPicker": "picking",
    "RowRecorder": "record",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
