"""The mobile platform's algorithms (section 1.2: map creation, localisation; planning, motion
control and safety come next), each written by the kit to teach it, none tied to a simulator.

=====================  ==========================================================================
:mod:`.se2`            planar poses ``(x, y, theta)``: compose, inverse, relative, points_to
:mod:`.odometry`       the base's datasheet (:class:`DiffDriveSpec`) and wheel odometry
:mod:`.lidar`          the scanner's datasheet (:class:`LidarSpec`), its sensor model
                       (:func:`measure`), a scan (:class:`Scan`) and a numpy ray caster
:mod:`.grid`           the log-odds occupancy grid, the three-state map and ROS map files
:mod:`.mapping`        scan-to-map SLAM: point-to-line ICP (:class:`ScanMatcher`), :class:`Mapper`
:mod:`.localise`       Monte Carlo localisation: distance transform, likelihood field, particle
                       filter with low-variance resampling and recovery
:mod:`.drive`          the survey drives' waypoint follower
:mod:`.costmap`        Nav2's inflated costmap from a map and the base's footprint
:mod:`.plan`           A* on the costmap; the picking stops along a row
:mod:`.follow`         regulated pure pursuit, stopping at a stop's pose
:mod:`.safety`         the protective field sized from speed and braking
=====================  ==========================================================================

The simulated greenhouse they run in is :mod:`labkit.sim.row`. Names load on first use.
"""

import importlib

_EXPORTS = {
    "compose": "se2",
    "inverse": "se2",
    "relative": "se2",
    "points_to": "se2",
    "DiffDriveSpec": "odometry",
    "DEFAULT_BASE": "odometry",
    "LidarSpec": "lidar",
    "DEFAULT_LIDAR": "lidar",
    "Scan": "lidar",
    "measure": "lidar",
    "cast_rays": "lidar",
    "LogOddsGrid": "grid",
    "OccupancyMap": "grid",
    "save_map": "grid",
    "load_map": "grid",
    "ScanMatcher": "mapping",
    "Mapper": "mapping",
    "distance_transform": "localise",
    "LikelihoodField": "localise",
    "MotionNoise": "localise",
    "ParticleFilter": "localise",
    "low_variance_resample": "localise",
    "WaypointFollower": "drive",
    "Costmap": "costmap",
    "build_costmap": "costmap",
    "astar": "plan",
    "Plan": "plan",
    "WorkingWindow": "plan",
    "picking_stops": "plan",
    "RegulatedPurePursuit": "follow",
    "PursuitParams": "follow",
    "SafetyParams": "safety",
    "SafetyMonitor": "safety",
    "protective_length": "safety",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
