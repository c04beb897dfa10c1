"""One PyBullet client per rig, headless, with the library's quirks wrapped once.

- Always ``DIRECT`` mode (no window) unless a GUI is asked for and a display exists.
- An explicit time step and explicit ``stepSimulation()``; never real-time mode.
- ``BulletClient.__del__`` raises at interpreter exit if the client was never disconnected, so
  :class:`Simulation` disconnects in ``close()`` / on leaving a ``with`` block.
- PyBullet returns flat tuples; :meth:`Simulation.link_pose` and friends return numpy poses.
- PyBullet's C code prints banners past Python's ``sys.stdout`` and ``sys.stderr``:
  ``pybullet build time: ...`` to file descriptor 2 when it is imported, ``argv[0]=`` to fd 1
  (where a command's ``--json`` document goes) at every connect. Both happen inside
  :func:`quiet_c_output` (fds 1 and 2 sent to ``/dev/null`` for the import and each connect), so
  stdout carries only what labkit prints and neither a terminal nor a notebook shows the banners.
  Import PyBullet in labkit as ``from labkit.sim.client import pybullet``.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import os
import sys

import numpy as np

from labkit.errors import ConfigurationError
from labkit.kinematics.dh import pose_from_rotation_translation
from labkit.kinematics.rotations import matrix_from_quat_xyzw, quat_xyzw_from_matrix

__all__ = [
    "Simulation",
    "SimIO",
    "TIME_STEP",
    "pose_from_pos_quat",
    "pos_quat_from_pose",
    "quiet_c_output",
    "pybullet",
]


def _flush_c_stdio() -> None:
    """Flush C's stdio buffers: a pipe's are full-buffered, and would be written after the
    redirection is undone."""
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError, TypeError):  # no C library to ask (not on POSIX)
        pass


@contextlib.contextmanager
def quiet_c_output():
    r"""Within the block, what C code writes to file descriptors 1 and 2 goes to ``/dev/null``.

    PyBullet's banners (``pybullet build time``, ``argv[0]=``) are printed from C and bypass
    ``sys.stdout``; this redirects at the level of the operating system (:func:`os.dup2`),
    flushing Python's and C's buffers on the way in and out. It is process-wide for its (short)
    duration: keep only an import or a connect inside it (PyBullet reports a failed connect by
    raising, not by printing).

    >>> import subprocess, sys
    >>> code = "import os\nfrom labkit.sim.client import quiet_c_output\n"
    >>> code += "with quiet_c_output():\n    os.write(1, b'banner'); os.write(2, b'banner')\n"
    >>> code += "print('data')"
    >>> r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    >>> r.stdout, r.stderr
    ('data\n', '')
    """
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, ValueError, OSError):  # closed or replaced by a stand-in
            pass
    try:
        saved = [os.dup(fd) for fd in (1, 2)]
    except OSError:  # no fd 1 or 2 at all: nothing to protect
        yield
        return
    target = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in (1, 2):
            os.dup2(target, fd)
        yield
    finally:
        _flush_c_stdio()
        for fd, old in zip((1, 2), saved):
            os.dup2(old, fd)
            os.close(old)
        os.close(target)


with quiet_c_output():  # "pybullet build time: ..."
    import pybullet
    from pybullet_utils import bullet_client

#: Physics time step (s): PyBullet's default 240 Hz, which is also the kit's control rate.
TIME_STEP = 1.0 / 240.0


def pose_from_pos_quat(pos, quat) -> np.ndarray:
    """4x4 pose from PyBullet's flat position and (x, y, z, w) quaternion (the rotation by
    :func:`labkit.kinematics.rotations.matrix_from_quat_xyzw`).

    >>> import numpy as np
    >>> pose_from_pos_quat([1, 2, 3], [0, 0, 0, 1])[:3, 3]
    array([1., 2., 3.])
    """
    return pose_from_rotation_translation(matrix_from_quat_xyzw(quat), pos)


def pos_quat_from_pose(T) -> tuple[list[float], list[float]]:
    """PyBullet's flat (position, (x, y, z, w) quaternion) lists from a 4x4 pose (the quaternion
    by :func:`labkit.kinematics.rotations.quat_xyzw_from_matrix`, with w >= 0).

    >>> import numpy as np
    >>> p, q = pos_quat_from_pose(np.eye(4))
    >>> p, [round(v, 12) for v in q]
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    """
    T = np.asarray(T, dtype=np.float64)
    return T[:3, 3].tolist(), quat_xyzw_from_matrix(T[:3, :3]).tolist()


class Simulation:
    """A PyBullet physics client, one per rig.

    Parameters
    ----------
    gui : bool
        Open PyBullet's window (only where a display exists; otherwise a clear error).
    time_step : float
        Physics step in seconds.

    Examples
    --------
    >>> with Simulation() as sim:
    ...     sim.step(24)
    ...     round(sim.time, 6)
    0.1
    """

    def __init__(self, gui: bool = False, time_step: float = TIME_STEP):
        if not (0 < time_step <= 0.05):
            raise ConfigurationError(f"time_step must be in (0, 0.05] s, got {time_step}")
        if gui and not os.environ.get("DISPLAY"):
            raise ConfigurationError(
                "--gui needs a display (DISPLAY is not set); run without --gui"
            )
        mode = pybullet.GUI if gui else pybullet.DIRECT
        with quiet_c_output():  # "argv[0]=" (and, for the GUI, OpenGL's details)
            self.p = bullet_client.BulletClient(connection_mode=mode)
        self.time_step = float(time_step)
        self.p.setTimeStep(self.time_step)
        self.p.setRealTimeSimulation(0)
        self.p.setGravity(0.0, 0.0, -9.81)
        self.steps = 0
        self._step_once = self.bind(pybullet.stepSimulation)

    @property
    def time(self) -> float:
        """Simulated seconds since the client started (or was last reset)."""
        return self.steps * self.time_step

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps."""
        step_once = self._step_once
        for _ in range(int(n)):
            step_once()
        self.steps += int(n)

    def bind(self, fn, *args, **kwargs):
        """A pybullet function with leading arguments fixed and bound to this client, for calls
        made every control tick (BulletClient looks each call up and inspects it).

        >>> with Simulation() as sim:
        ...     sim.bind(pybullet.getNumBodies)()
        0
        """
        return functools.partial(fn, *args, physicsClientId=self.p._client, **kwargs)

    def reset(self) -> None:
        """Remove every body and start the clock again (same settings)."""
        self.p.resetSimulation()
        self.p.setTimeStep(self.time_step)
        self.p.setGravity(0.0, 0.0, -9.81)
        self.steps = 0

    def link_pose(self, body: int, link: int) -> np.ndarray:
        """World pose of a link's URDF frame (``link = -1`` for the base)."""
        if link < 0:
            pos, quat = self.p.getBasePositionAndOrientation(body)
        else:
            st = self.p.getLinkState(body, link, computeForwardKinematics=True)
            pos, quat = st[4], st[5]
        return pose_from_pos_quat(pos, quat)

    def body_pose(self, body: int) -> np.ndarray:
        return self.link_pose(body, -1)

    def close(self) -> None:
        if getattr(self, "p", None) is not None:
            try:
                self.p.disconnect()
            except pybullet.error:  # already disconnected
                pass
            # BulletClient.__del__ would disconnect again, and fails at interpreter exit
            self.p._client = -1
            self.p = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):  # pragma: no cover - safety net; close() is the documented way
        try:
            self.close()
        except Exception:
            pass


class SimIO:
    """What every rig's I/O has in common: the world it drives in control ticks, and the clock.

    A rig's I/O (:class:`labkit.sim.bench.world.RigIO`,
    :class:`labkit.sim.greenhouse.world.GreenhouseIO`) is all its controller gets; it adds the
    rig's sensors and commands to this. ``world`` needs a ``sim`` (:class:`Simulation`) and an
    ``after_capture`` list of functions.

    Parameters
    ----------
    world : the rig's simulated world
    control_substeps : int
        Physics steps per control tick (1: the controller runs at the physics rate, 240 Hz).
    """

    def __init__(self, world, control_substeps: int = 1):
        if control_substeps < 1:
            raise ConfigurationError("control_substeps must be >= 1")
        self._w = world
        self.control_substeps = int(control_substeps)
        self.frames = 0
        #: Functions called after every control tick (the trial recorder uses this).
        self.tick_hooks: list = []

    @property
    def dt(self) -> float:
        """Seconds per control tick."""
        return self._w.sim.time_step * self.control_substeps

    @property
    def time(self) -> float:
        """Simulated seconds since the trial started."""
        return self._w.sim.time

    def _tick(self, *command) -> None:
        """One control tick: send the world's current commands (``command``: what the world's
        ``_apply_commands`` takes), step the physics, then :meth:`_after_tick`."""
        self._w._apply_commands(*command)
        self._w.sim.step(self.control_substeps)
        self._after_tick()

    def _after_tick(self) -> None:
        for hook in self.tick_hooks:
            hook()

    def wait(self, seconds: float) -> None:
        """Hold the current targets for ``seconds`` of simulated time."""
        for _ in range(int(round(seconds / self.dt))):
            self._tick()

    def _captured(self) -> None:
        """Count a frame and run the world's after-capture hooks (tests use them to change the
        world behind the camera's back)."""
        self.frames += 1
        for hook in list(self._w.after_capture):
            hook()
