"""The greenhouse of section 3: a stereo pair and a pruner on a gantry in front of a pepper plant.

=====================  ==========================================================================
:mod:`.layout`         what the controller, checks and views know: :class:`GreenhouseLayout`, the
                       cameras' orientation ``R_GC``, the plant's colour, the scene description
                       and :func:`sample_scene` (no PyBullet)
:mod:`.world`          :class:`GreenhouseWorld` (the ground truth) and :class:`GreenhouseIO` (the
                       controller's only window onto it)
:mod:`.vision`         :class:`StereoVision`: peppers and their stems from the stereo pair
:mod:`.control`        the gantry's axis controller and the coordinator (on
                       :class:`labkit.sim.task.StateMachine`)
:mod:`.rig`            :class:`GreenhouseRig`: build a scene, pick and score
                       (:func:`labkit.sim.task.score` of the world's truth); guarded trials
=====================  ==========================================================================

Names load on first use, so importing this package does not start PyBullet.
"""

import importlib

_EXPORTS = {
    "GreenhouseLayout": "layout",
    "DEFAULT_GREENHOUSE": "layout",
    "GreenhouseScene": "layout",
    "HangingPepper": "layout",
    "Leaf": "layout",
    "sample_scene": "layout",
    "GreenhouseWorld": "world",
    "GreenhouseIO": "world",
    "StereoVision": "vision",
    "GreenhouseCoordinator": "control",
    "GreenhouseFailure": "control",
    "GreenhouseReport": "control",
    "GreenhouseState": "control",
    "GantryController": "control",
    "GreenhouseRig": "rig",
    "GreenhouseRecorder": "rig",
    "guarded_trials": "rig",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
