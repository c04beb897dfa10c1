"""The checks of notebooks 09b and 09c beyond the typical mistakes: other right answers pass
(a loop, another formula), the kit's own functions do not count as the student's, and the
references agree with the kit's algorithms they stand for."""

import numpy as np

from labkit import checks
from labkit.checks.mobile_base import resample_reference
from labkit.checks.row_harvest import curvature_reference
from labkit.mobile.follow import RegulatedPurePursuit, carrot_point
from labkit.mobile.localise import low_variance_resample
from labkit.mobile.safety import protective_length


def test_thrun_s_loop_passes_the_resampling_check():
    def resample(particles, weights, r):  # table 4.4 as printed, with a while loop
        w = weights / weights.sum()
        n, out, c, i = len(w), [], w[0], 0
        for m in range(n):
            u = r + m / n
            while u > c:
                i += 1
                c += w[i]
            out.append(particles[i])
        return np.array(out), np.full(n, 1.0 / n)

    assert checks.check_resample(resample, raise_on_fail=False).passed


def test_the_kit_s_resampler_is_not_the_student_s():
    class Fixed:
        def __init__(self, r):
            self.r = r

        def uniform(self, low, high):
            return self.r

    def resample(particles, weights, r):
        keep = low_variance_resample(weights, Fixed(r))
        return particles[keep], np.full(len(keep), 1.0 / len(keep))

    res = checks.check_resample(resample, raise_on_fail=False)
    assert not res.passed and any("low_variance_resample" in p for p in res.problems), res


def test_resample_reference_copies_by_weight():
    p = np.arange(12.0).reshape(4, 3)
    new_p, new_w = resample_reference(p, np.array([0.0, 3.0, 1.0, 0.0]), 0.1)
    assert new_p[:, 0].tolist() == [3.0, 3.0, 3.0, 6.0] and np.allclose(new_w, 0.25)


def test_unwrapped_headings_are_the_same_poses():
    def move_particles(particles, delta, eps):
        d = delta + eps
        th = particles[:, 2]
        x = particles[:, 0] + np.cos(th) * d[:, 0] - np.sin(th) * d[:, 1]
        y = particles[:, 1] + np.sin(th) * d[:, 0] + np.cos(th) * d[:, 1]
        return np.column_stack([x, y, th + d[:, 2] + 2 * np.pi])  # a turn too many: same pose

    assert checks.check_motion_model(move_particles, raise_on_fail=False).passed


def test_the_curvature_reference_is_the_arc_through_the_carrot():
    # a base at (1, 2) facing +y, the carrot 0.5 m ahead and 0.2 m to its right (the -x side)
    pose, carrot = np.array([1.0, 2.0, np.pi / 2]), np.array([1.2, 2.5])
    kappa = curvature_reference(pose, carrot)
    # the circle of radius 1/|kappa| tangent to the heading passes through the carrot
    centre = pose[:2] + np.array([-np.sin(pose[2]), np.cos(pose[2])]) / kappa
    assert kappa < 0 and np.isclose(np.linalg.norm(carrot - centre), 1 / abs(kappa))
    # and it is what the follower steers by towards its carrot
    path = np.array([[1.0, 2.0], [1.2, 2.5], [1.2, 4.0]])
    c, _ = carrot_point(path, pose, 0.6)
    assert np.isclose(
        curvature_reference(pose, c),
        RegulatedPurePursuit.curvature_to([c[1] - 2.0, -(c[0] - 1.0)]),
    )


def test_the_kit_s_field_length_is_not_the_student_s():
    def field_length(v, reaction_time, brake_decel, margin):
        from labkit.mobile.safety import SafetyParams

        return protective_length(v, SafetyParams(reaction_time, brake_decel, margin))

    res = checks.check_stopping_distance(field_length, raise_on_fail=False)
    assert not res.passed and any("protective_length" in p for p in res.problems), res
