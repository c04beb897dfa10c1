r"""Compiled kernels: forward kinematics, every link frame and the geometric Jacobian of any
serial chain given as a DH table (modified or standard, revolute or prismatic joints).

Each kernel is scalar code over one pose inside a ``prange`` loop over the batch (over blocks of
:data:`FK_BLOCK` poses for FK, whose joint cosines and sines come first from one vectorised
:func:`sincos_array` pass), compiled by numba, so one pose and 10^5 poses take the same code
path and both cores share a batch. The
readable numpy reference is :meth:`labkit.kinematics.serial.SerialArm.fk_reference`; tests
hold these kernels to it and to an independent product of DH matrices.

The table reaches a kernel as arrays ``kin = (a, ca, sa, dc, thc, jt, std, base, tool)``:
row ``j`` has link length ``a[j]``, twist cosine and sine ``ca[j], sa[j]``, constant ``d``
``dc[j]`` and constant angle ``thc[j]``; ``jt[j]`` is 0 for a revolute joint
(:math:`\theta = q_j + thc_j,\ d = dc_j`) and 1 for a prismatic one
(:math:`\theta = thc_j,\ d = q_j + dc_j`); ``std`` selects the standard (distal) convention
:math:`R_z(\theta) D_z(d) D_x(a) R_x(\alpha)` instead of the modified (Craig) one of eq. (2),
:math:`R_x(\alpha) D_x(a) R_z(\theta) D_z(d)`; ``base`` and ``tool`` are 4 x 4 poses
(world to frame 0, flange to tool).

Threads, forks and Ctrl-C. Importing this module sets numba's threading layer to
:data:`THREADING_LAYER` (``'workqueue'``, numba's own scheduler) unless the environment variable
``NUMBA_THREADING_LAYER`` already chooses one. numba's default on Linux is GNU OpenMP, after
which ``os.fork()`` kills the child ("fork() called from a process already using GNU OpenMP")
and a fork-based :mod:`multiprocessing` pool hangs; the workqueue layer is fork-safe. It is not
safe for two threads launching parallel kernels at once, so :func:`run_batch` lets one thread at
a time use the parallel twin of a kernel and runs the others' batches on the serial twin (the
same code, same results). Batches smaller than :data:`PARALLEL_MIN_BATCH` always run serially
(no thread start-up for one pose), and long batches run in chunks of :data:`CHUNK_SIZE` rows so
that Ctrl-C is delivered between two chunks.

Compiled-code cache. The kernels are cached on disk (numba ``cache=True``) under
:data:`CACHE_DIR`, a per-user cache directory (``$LABKIT_CACHE_DIR``, else the platform's user
cache directory + ``labkit/numba``), never inside the installed package; an explicit
``NUMBA_CACHE_DIR`` wins. Either way the kernels go in a sub-directory named by a fingerprint
of their sources (:func:`sources_fingerprint`: numba alone would keep a kernel compiled
against an old version of a kernel it calls).

The chain product exploits the structure of eq. (2): multiplying a pose ``T`` by the modified
link transform only mixes T's columns,

.. math::

    [t_0\ t_1\ t_2\ t_3]\,{}^{i-1}T_i =
    [c\theta\, t_0 + s\theta c\alpha\, t_1 + s\theta s\alpha\, t_2,\;
     -s\theta\, t_0 + c\theta c\alpha\, t_1 + c\theta s\alpha\, t_2,\;
     -s\alpha\, t_1 + c\alpha\, t_2,\;
     a\, t_0 - s\alpha d\, t_1 + c\alpha d\, t_2 + t_3]

and likewise for the standard transform (:func:`_apply_link`).
"""

from __future__ import annotations

import math
import os
import sys
import threading

import numba
import numpy as np
from numba import njit, prange

#: numba's threading layer for the kit's parallel kernels: fork-safe (see the module docstring).
THREADING_LAYER = "workqueue"
#: Batches smaller than this run on one thread (thread start-up costs more than it saves).
PARALLEL_MIN_BATCH = 512
#: Rows per kernel call: a longer batch runs in chunks, between which Python can deliver
#: KeyboardInterrupt (one chunk of FK or closed-form IK takes a few tens of milliseconds).
CHUNK_SIZE = 1 << 16


def _user_cache_dir() -> str:
    """Where the compiled kernels are cached: ``$LABKIT_CACHE_DIR``, else the platform's user
    cache directory (``%LOCALAPPDATA%``, ``~/Library/Caches``, ``$XDG_CACHE_HOME`` or
    ``~/.cache``) + ``labkit``; then ``numba``."""
    root = os.environ.get("LABKIT_CACHE_DIR")
    if not root:
        home = os.path.expanduser("~")
        if sys.platform == "win32":
            root = os.path.join(os.environ.get("LOCALAPPDATA") or home, "labkit", "Cache")
        elif sys.platform == "darwin":
            root = os.path.join(home, "Library", "Caches", "labkit")
        else:
            root = os.path.join(
                os.environ.get("XDG_CACHE_HOME") or os.path.join(home, ".cache"), "labkit"
            )
    return os.path.join(root, "numba")


#: The modules whose compiled kernels are cached (they call each other's kernels).
KERNEL_SOURCES = (
    "kinematics/_kernels.py",
    "kinematics/closed_form.py",
    "kinematics/family.py",
    "kinematics/numeric.py",
    "mobile/localise.py",
)


def sources_fingerprint() -> str:
    """The first 16 hex digits of the SHA-256 of :data:`KERNEL_SOURCES`' texts.

    numba checks a cached kernel against its own file's time stamp only, not against the
    files of the kernels it calls, so a change to ``_kernels.py`` alone would leave
    ``closed_form.py``'s cached kernels compiled from the old code. The cache lives in a
    directory named by this fingerprint instead: any change to any of them compiles afresh.
    """
    import hashlib

    h = hashlib.sha256()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for rel in KERNEL_SOURCES:
        with open(os.path.join(root, *rel.split("/")), "rb") as f:
            h.update(f.read())
    return h.hexdigest()[:16]


#: The per-user directory of the compiled-kernel cache (see the module docstring), one
#: sub-directory per version of the kernels' sources (:func:`sources_fingerprint`).
CACHE_DIR = os.path.join(
    os.environ.get("NUMBA_CACHE_DIR") or _user_cache_dir(), "kernels-" + sources_fingerprint()
)


def kernel(*, parallel: bool = False, inline: str = "never"):
    """``numba.njit(cache=True, ...)`` whose on-disk cache is :data:`CACHE_DIR`.

    numba picks a function's cache directory when it is decorated, from
    ``numba.config.CACHE_DIR``; this sets that for the kit's kernels only and restores it, so
    other packages' caches are left where they were."""

    def decorate(f):
        saved = numba.config.CACHE_DIR
        numba.config.CACHE_DIR = CACHE_DIR
        try:
            return njit(cache=True, parallel=parallel, inline=inline)(f)
        finally:
            numba.config.CACHE_DIR = saved

    return decorate


def _configure_numba() -> None:
    """Choose :data:`THREADING_LAYER` before any parallel kernel has started numba's threads.

    An explicit ``NUMBA_THREADING_LAYER`` in the environment wins; once numba's threads run, the
    layer can no longer change and is left as it is.
    """
    if os.environ.get("NUMBA_THREADING_LAYER"):
        return
    from numba.np.ufunc import parallel

    if not getattr(parallel, "_is_initialized", False):
        numba.config.THREADING_LAYER = THREADING_LAYER


_configure_numba()

#: Held by the one thread that runs a parallel kernel (workqueue is not thread-safe).
_PARALLEL_LOCK = threading.Lock()


def _reset_lock_in_child() -> None:
    global _PARALLEL_LOCK
    _PARALLEL_LOCK = threading.Lock()  # a fork while another thread held it must not block


os.register_at_fork(after_in_child=_reset_lock_in_child)


def call_kernel(parallel_kernel, serial_kernel, rows: int, *args):
    """``parallel_kernel(*args)`` for ``rows >= PARALLEL_MIN_BATCH`` if no other thread is running
    a parallel kernel, else ``serial_kernel(*args)`` (the same code on one thread, same results)."""
    if rows < PARALLEL_MIN_BATCH:
        return serial_kernel(*args)
    if _PARALLEL_LOCK.acquire(blocking=False):
        try:
            _configure_numba()  # again: numba re-reads its config when NUMBA_* variables change
            return parallel_kernel(*args)
        finally:
            _PARALLEL_LOCK.release()
    return serial_kernel(*args)


def run_batch(parallel_kernel, serial_kernel, n: int, args) -> None:
    """Run a kernel over rows ``0 .. n-1`` in chunks of :data:`CHUNK_SIZE` rows (between which
    KeyboardInterrupt is delivered); ``args(start, stop)`` gives its arguments for rows
    ``start:stop`` (``args(None, None)``: the whole arrays). Each chunk goes through
    :func:`call_kernel`."""
    if n <= CHUNK_SIZE:
        call_kernel(parallel_kernel, serial_kernel, n, *args(None, None))
        return
    for start in range(0, n, CHUNK_SIZE):
        stop = min(start + CHUNK_SIZE, n)
        call_kernel(parallel_kernel, serial_kernel, stop - start, *args(start, stop))


@kernel(inline="always")
def _apply_link(T, a, ca, sa, d, ct, st, std):
    # T (4x4, last row implicit [0 0 0 1]) <- T @ link(a, alpha, d, theta), in place.
    if std:  # Rz(theta) Dz(d) Dx(a) Rx(alpha)
        for r in range(3):
            t0, t1, t2, t3 = T[r, 0], T[r, 1], T[r, 2], T[r, 3]
            T[r, 0] = ct * t0 + st * t1
            T[r, 1] = -st * ca * t0 + ct * ca * t1 + sa * t2
            T[r, 2] = st * sa * t0 - ct * sa * t1 + ca * t2
            T[r, 3] = a * ct * t0 + a * st * t1 + d * t2 + t3
    else:  # Rx(alpha) Dx(a) Rz(theta) Dz(d), eq. (2)
        for r in range(3):
            t0, t1, t2, t3 = T[r, 0], T[r, 1], T[r, 2], T[r, 3]
            T[r, 0] = ct * t0 + st * ca * t1 + st * sa * t2
            T[r, 1] = -st * t0 + ct * ca * t1 + ct * sa * t2
            T[r, 2] = -sa * t1 + ca * t2
            T[r, 3] = a * t0 - sa * d * t1 + ca * d * t2 + t3


@kernel(inline="always")
def _joint_th_d(j, q, dc, thc, jt):
    # link j's theta and d at joint value q[j]: q turns a revolute joint, slides a prismatic one
    if jt[j] == 0:
        return q[j] + thc[j], dc[j]
    return thc[j], q[j] + dc[j]


@kernel(inline="always")
def _link_j(T, j, q, a, ca, sa, dc, thc, jt, std):
    # T <- T @ (link j at joint value q[j])
    th, d = _joint_th_d(j, q, dc, thc, jt)
    _apply_link(T, a[j], ca[j], sa[j], d, math.cos(th), math.sin(th), std)


@kernel(inline="always")
def _set(T, M):
    for r in range(4):
        for c in range(4):
            T[r, c] = M[r, c]


@kernel(inline="always")
def _mul_right(T, M):
    # T <- T @ M for rigid 4x4 T and M (last rows [0 0 0 1]), in place, row by row.
    for r in range(3):
        t0, t1, t2, t3 = T[r, 0], T[r, 1], T[r, 2], T[r, 3]
        for c in range(4):
            T[r, c] = t0 * M[0, c] + t1 * M[1, c] + t2 * M[2, c] + t3 * M[3, c]


@kernel(inline="always")
def _chain(q, a, ca, sa, dc, thc, jt, std, base, T, Z, O, store):
    """T <- base @ A_1(q_1) ... A_n(q_n), the chain product of eq. (5), and with ``store``
    each joint's axis Z[j] and a point on it O[j] (see :func:`_jacobian_one`).

    The running pose lives in twelve local scalars (the columns mixed as in the module
    docstring), so the product never round-trips through memory: one pass serves both FK and
    the Jacobian."""
    x0, x1, x2, x3 = base[0, 0], base[0, 1], base[0, 2], base[0, 3]
    y0, y1, y2, y3 = base[1, 0], base[1, 1], base[1, 2], base[1, 3]
    z0, z1, z2, z3 = base[2, 0], base[2, 1], base[2, 2], base[2, 3]
    for j in range(a.shape[0]):
        if store and std:  # standard DH: joint j turns about z of frame j-1
            Z[j, 0], Z[j, 1], Z[j, 2] = x2, y2, z2
            O[j, 0], O[j, 1], O[j, 2] = x3, y3, z3
        th, d = _joint_th_d(j, q, dc, thc, jt)
        ct, st = math.cos(th), math.sin(th)
        c, s, l = ca[j], sa[j], a[j]
        if std:  # Rz(theta) Dz(d) Dx(a) Rx(alpha)
            n0 = ct * x0 + st * x1
            v = ct * x1 - st * x0
            x3 = l * n0 + d * x2 + x3
            x0, x1, x2 = n0, c * v + s * x2, c * x2 - s * v
            n0 = ct * y0 + st * y1
            v = ct * y1 - st * y0
            y3 = l * n0 + d * y2 + y3
            y0, y1, y2 = n0, c * v + s * y2, c * y2 - s * v
            n0 = ct * z0 + st * z1
            v = ct * z1 - st * z0
            z3 = l * n0 + d * z2 + z3
            z0, z1, z2 = n0, c * v + s * z2, c * z2 - s * v
        else:  # Rx(alpha) Dx(a) Rz(theta) Dz(d), eq. (2)
            u = c * x1 + s * x2
            n2 = c * x2 - s * x1
            x3 = l * x0 + d * n2 + x3
            x0, x1, x2 = ct * x0 + st * u, ct * u - st * x0, n2
            u = c * y1 + s * y2
            n2 = c * y2 - s * y1
            y3 = l * y0 + d * n2 + y3
            y0, y1, y2 = ct * y0 + st * u, ct * u - st * y0, n2
            u = c * z1 + s * z2
            n2 = c * z2 - s * z1
            z3 = l * z0 + d * n2 + z3
            z0, z1, z2 = ct * z0 + st * u, ct * u - st * z0, n2
        if store and not std:  # modified DH: joint j turns about z of frame j
            Z[j, 0], Z[j, 1], Z[j, 2] = x2, y2, z2
            O[j, 0], O[j, 1], O[j, 2] = x3, y3, z3
    T[0, 0], T[0, 1], T[0, 2], T[0, 3] = x0, x1, x2, x3
    T[1, 0], T[1, 1], T[1, 2], T[1, 3] = y0, y1, y2, y3
    T[2, 0], T[2, 1], T[2, 2], T[2, 3] = z0, z1, z2, z3
    T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0


# fdlibm's (FreeBSD msun) sin and cos kernels on [-pi/4, pi/4] and its Cody-Waite split of
# pi/2: P1 and P2 have 33 significant bits, so k * P1 and k * P2 are exact for |k| < 2^20.
_TWO_OVER_PI = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
#: Largest |angle| (rad) that :func:`sincos_array` reduces itself; beyond it calls libm.
SINCOS_MAX = 1e5


@kernel(inline="always")
def sincos_array(x, c, s):
    """``c[i], s[i] <- cos x[i], sin x[i]`` for 1-D arrays (``c``, ``s`` at least as long).

    Branch-free scalar code, so the compiler vectorises the loop (4 angles per AVX2 operation):
    fdlibm's polynomial kernels on the angle reduced by a multiple ``k`` of pi/2 (three-part
    Cody-Waite reduction, exact products), then the quadrant ``k mod 4`` by selection. Error
    within 1 ulp of the true value plus about 1e-22 rad from the reduction (libm's own
    ``cos``/``sin`` cost about 30 ns a pair here, one angle at a time). The rare angle beyond
    :data:`SINCOS_MAX` (the reduction's range) goes to libm in a second pass; NaN gives NaN."""
    m = x.shape[0]
    big = 0
    for i in range(m):
        v = x[i]
        k = math.floor(v * _TWO_OVER_PI + 0.5)
        r1 = v - k * _PIO2_1  # exact
        w = k * _PIO2_2  # exact
        r = r1 - w
        y = r - (k * _PIO2_2T - ((r1 - r) - w))
        z = y * y
        sp = y + (z * y) * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        hz = 0.5 * z
        t = 1.0 - hz
        pc = _C4 + z * (_C5 + z * _C6)
        cp = t + (((1.0 - t) - hz) + z * (z * (_C1 + z * (_C2 + z * (_C3 + z * pc)))))
        quad = k - 4.0 * math.floor(k * 0.25)  # k mod 4: 0, 1, 2, 3
        odd = quad - 2.0 * math.floor(quad * 0.5) != 0.0
        ss = cp if odd else sp
        cc = sp if odd else cp
        s[i] = -ss if quad >= 2.0 else ss  # sin x = s, c, -s, -c in quadrants 0..3
        c[i] = -cc if abs(quad - 1.5) < 1.0 else cc  # cos x = c, -s, -c, s
        big += 0 if abs(v) <= SINCOS_MAX else 1  # NaN too
    if big:
        for i in range(m):
            if not abs(x[i]) <= SINCOS_MAX:
                c[i], s[i] = math.cos(x[i]), math.sin(x[i])


# atan on |u| <= tan(pi/8): fdlibm's (FreeBSD msun s_atan.c) odd polynomial, within 1 ulp.
_AT0, _AT1, _AT2 = (
    3.33333333333329318027e-01,
    -1.99999999998764832476e-01,
    1.42857142725034663711e-01,
)
_AT3, _AT4, _AT5 = (
    -1.11111104054623557880e-01,
    9.09088713343650656196e-02,
    -7.69187620504482999495e-02,
)
_AT6, _AT7, _AT8 = (
    6.66107313738753120669e-02,
    -5.83357013379057348645e-02,
    4.97687799461593236017e-02,
)
_AT9, _AT10 = -3.65315727442169155270e-02, 1.62858201153657823623e-02
_TAN_PI_8 = 0.41421356237309503  # tan(pi / 8)
#: k pi/4 (k = 0 .. 4) as a double plus the rest.
_QPI_HI = (0.0, 0.7853981633974483, 1.5707963267948966, 2.356194490192345, 3.141592653589793)
_QPI_LO = (
    0.0,
    3.061616997868383e-17,
    6.123233995736766e-17,
    9.184850993605148e-17,
    1.2246467991473532e-16,
)
_H1, _H2, _H3, _H4 = _QPI_HI[1:]
_L1, _L2, _L3, _L4 = _QPI_LO[1:]


@kernel(inline="always")
def atan2(y, x):
    """``math.atan2(y, x)`` for finite ``x, y`` (or NaN) as branch-free arithmetic with one
    division, within 2 ulp of libm's and the same where ``x`` or ``y`` is +-0 (+-0, +-pi/2,
    +-pi); about 5 ns a call in a loop of independent calls where libm's takes 30 (inside the
    closed-form IK kernel the gain is smaller: about a tenth of a pose's time).

    With ``mn, mx`` the smaller and larger of ``|x|, |y|``, ``atan(mn/mx) = pi/4 + atan(u)``,
    ``u = (mn - mx)/(mn + mx)``, if ``mn/mx > tan(pi/8)``, else ``atan(u)``, ``u = mn/mx``
    (fdlibm's polynomial for ``|u| <= 7/16``); the quadrant then makes the angle
    ``k pi/4 +- atan(u)`` (``k = 0 .. 4``, one rounding), and ``y`` gives its sign."""
    ax, ay = abs(x), abs(y)
    steep = ay > ax
    mn = ax if steep else ay
    mx = ay if steep else ax
    big = mn > _TAN_PI_8 * mx
    num = mn - mx if big else mn
    den = mn + mx if big else mx
    u = num / den if den > 0.0 else 0.0
    z = u * u
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    neg_x = math.copysign(1.0, x) < 0.0  # also x = -0.0: atan2(+-0, -0) = +-pi
    # x > 0: atan(mn/mx), or pi/2 - it if steep; x < 0: pi - atan(mn/mx), or pi/2 + it
    plus = steep == neg_x
    v = u if plus else -u
    k = 2 if steep else (4 if neg_x else 0)
    if big:
        k = k + 1 if plus else k - 1
    hi = 0.0 if k == 0 else (_H1 if k == 1 else (_H2 if k == 2 else (_H3 if k == 3 else _H4)))
    lo = 0.0 if k == 0 else (_L1 if k == 1 else (_L2 if k == 2 else (_L3 if k == 3 else _L4)))
    r = hi - ((v * (s1 + s2) - lo) - v)
    if mx == 0.0:  # atan2(+-0, +0) = +-0, atan2(+-0, -0) = +-pi
        r = _H4 if neg_x else 0.0
    if x != x or y != y:
        return x + y  # NaN
    return math.copysign(r, y)


@kernel(inline="always")
def atan2_array(y, x, out, m):
    """``out[i] <- atan2(y[i], x[i])`` for ``i < m`` (``out`` may be ``y`` or ``x``): the same
    operations as :func:`atan2`, hence the same values, bit for bit, written as selections
    only, so that the compiler vectorises the loop (4 pairs per AVX2 operation): about a tenth
    of the cost of the scalar calls where these pairs are produced."""
    for i in range(m):
        yi, xi = y[i], x[i]
        ax, ay = abs(xi), abs(yi)
        steep = ay > ax
        mn = ax if steep else ay
        mx = ay if steep else ax
        big = mn > _TAN_PI_8 * mx
        num = mn - mx if big else mn
        den = mn + mx if big else mx
        u = num / den if den > 0.0 else 0.0
        z = u * u
        w = z * z
        s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
        s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
        neg_x = math.copysign(1.0, xi) < 0.0
        plus = steep == neg_x
        v = u if plus else -u
        k = 2.0 if steep else (4.0 if neg_x else 0.0)
        k = k + (1.0 if plus else -1.0) if big else k
        hi = 0.0 if k == 0.0 else (_H1 if k == 1.0 else (_H2 if k == 2.0 else _H3))
        hi = _H4 if k == 4.0 else hi
        lo = 0.0 if k == 0.0 else (_L1 if k == 1.0 else (_L2 if k == 2.0 else _L3))
        lo = _L4 if k == 4.0 else lo
        r = hi - ((v * (s1 + s2) - lo) - v)
        r = (_H4 if neg_x else 0.0) if mx == 0.0 else r
        r = math.copysign(r, yi)
        out[i] = xi + yi if (xi != xi or yi != yi) else r


@kernel(inline="always")
def _link(X, ct, st, l, c, s, d, std):
    """The running pose ``X`` (12 scalars, rows 0-2) times one DH link of cosine and sine
    ``ct, st`` of its angle: :func:`_chain`'s column mixing (module docstring)."""
    x0, x1, x2, x3, y0, y1, y2, y3, z0, z1, z2, z3 = X
    if std:  # Rz(theta) Dz(d) Dx(a) Rx(alpha)
        n0 = ct * x0 + st * x1
        v = ct * x1 - st * x0
        x0, x1, x2, x3 = n0, c * v + s * x2, c * x2 - s * v, l * n0 + d * x2 + x3
        n0 = ct * y0 + st * y1
        v = ct * y1 - st * y0
        y0, y1, y2, y3 = n0, c * v + s * y2, c * y2 - s * v, l * n0 + d * y2 + y3
        n0 = ct * z0 + st * z1
        v = ct * z1 - st * z0
        z0, z1, z2, z3 = n0, c * v + s * z2, c * z2 - s * v, l * n0 + d * z2 + z3
    else:  # Rx(alpha) Dx(a) Rz(theta) Dz(d), eq. (2)
        u = c * x1 + s * x2
        n2 = c * x2 - s * x1
        x0, x1, x2, x3 = ct * x0 + st * u, ct * u - st * x0, n2, l * x0 + d * n2 + x3
        u = c * y1 + s * y2
        n2 = c * y2 - s * y1
        y0, y1, y2, y3 = ct * y0 + st * u, ct * u - st * y0, n2, l * y0 + d * n2 + y3
        u = c * z1 + s * z2
        n2 = c * z2 - s * z1
        z0, z1, z2, z3 = ct * z0 + st * u, ct * u - st * z0, n2, l * z0 + d * n2 + z3
    return (x0, x1, x2, x3, y0, y1, y2, y3, z0, z1, z2, z3)


#: Poses per block of the FK kernels: the block's joint angles go through one vectorised
#: :func:`sincos_array` pass, then each pose's chain product reads their cosines and sines.
FK_BLOCK = 256


@kernel(inline="always")
def _fk_block(q, lo, hi, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out, th, c, s):
    """``out[i] <- base @ A_1(q_i1) ... A_n(q_in) [@ tool]`` for rows ``lo .. hi-1``: the chain
    product of eq. (5) (eq. 7 with the tool), each link eq. (2) or its standard twin; ``th``,
    ``c``, ``s`` (at least ``(hi - lo) n``) are scratch."""
    n = a.shape[0]
    m = hi - lo
    for i in range(m):
        for j in range(n):
            th[i * n + j] = q[lo + i, j] + thc[j] if jt[j] == 0 else thc[j]
    sincos_array(th[: m * n], c, s)
    X0 = (base[0, 0], base[0, 1], base[0, 2], base[0, 3], base[1, 0], base[1, 1])
    X0 = X0 + (base[1, 2], base[1, 3], base[2, 0], base[2, 1], base[2, 2], base[2, 3])
    for i in range(m):
        X = X0
        for j in range(n):
            d = dc[j] if jt[j] == 0 else q[lo + i, j] + dc[j]
            X = _link(X, c[i * n + j], s[i * n + j], a[j], ca[j], sa[j], d, std)
        T = out[lo + i]
        T[0, 0], T[0, 1], T[0, 2], T[0, 3] = X[0], X[1], X[2], X[3]
        T[1, 0], T[1, 1], T[1, 2], T[1, 3] = X[4], X[5], X[6], X[7]
        T[2, 0], T[2, 1], T[2, 2], T[2, 3] = X[8], X[9], X[10], X[11]
        T[3, 0], T[3, 1], T[3, 2], T[3, 3] = 0.0, 0.0, 0.0, 1.0
        if use_tool:
            _mul_right(T, tool)


@kernel(parallel=True)
def _fk_batch_parallel(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out):
    rows, n = q.shape[0], a.shape[0]
    for b in prange((rows + FK_BLOCK - 1) // FK_BLOCK):
        th = np.empty(FK_BLOCK * n)
        c = np.empty(FK_BLOCK * n)
        s = np.empty(FK_BLOCK * n)
        lo = b * FK_BLOCK
        hi = min(rows, lo + FK_BLOCK)
        _fk_block(q, lo, hi, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out, th, c, s)


@kernel()
def _fk_batch_serial(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out):
    rows, n = q.shape[0], a.shape[0]
    size = min(rows, FK_BLOCK) * n
    th = np.empty(size)
    c = np.empty(size)
    s = np.empty(size)
    for lo in range(0, rows, FK_BLOCK):
        hi = min(rows, lo + FK_BLOCK)
        _fk_block(q, lo, hi, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out, th, c, s)


def fk_batch(q, kin, use_tool, out):
    """FK of ``q`` (N, n) into ``out`` (N, 4, 4) for the table ``kin`` (module docstring)."""
    args = (*kin, use_tool)
    if q.shape[0] < PARALLEL_MIN_BATCH:  # the one-pose path, without run_batch's overhead
        _fk_batch_serial(q, *args, out)
        return
    run_batch(
        _fk_batch_parallel, _fk_batch_serial, q.shape[0], lambda i, j: (q[i:j], *args, out[i:j])
    )


@kernel()
def _fk_all_one(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, F):
    # F (n+1 or n+2, 4, 4): frame 0 (= base) .. frame n [, tool]
    n = a.shape[0]
    _set(F[0], base)
    for j in range(n):
        _set(F[j + 1], F[j])
        _link_j(F[j + 1], j, q, a, ca, sa, dc, thc, jt, std)
    if use_tool:
        _set(F[n + 1], F[n])
        _mul_right(F[n + 1], tool)


@kernel(parallel=True)
def _fk_all_batch_parallel(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out):
    for i in prange(q.shape[0]):
        _fk_all_one(q[i], a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out[i])


@kernel()
def _fk_all_batch_serial(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out):
    for i in range(q.shape[0]):
        _fk_all_one(q[i], a, ca, sa, dc, thc, jt, std, base, tool, use_tool, out[i])


def fk_all_batch(q, kin, use_tool, out):
    """Every frame of ``q`` (N, n) into ``out`` (N, n+1[+1], 4, 4): frame 0 (the base pose),
    frame 1 .. frame n (the flange) and, with ``use_tool``, the tool frame."""
    args = (*kin, use_tool)
    if q.shape[0] < PARALLEL_MIN_BATCH:
        _fk_all_batch_serial(q, *args, out)
        return
    run_batch(
        _fk_all_batch_parallel,
        _fk_all_batch_serial,
        q.shape[0],
        lambda i, j: (q[i:j], *args, out[i:j]),
    )


@kernel(inline="always")
def _jacobian_from(T, Z, O, jt, end, J):
    """J (6, n) <- the geometric Jacobian from the axes Z, points O (n, 3) and the end pose T
    (see :func:`_jacobian_one`)."""
    px, py, pz = T[0, 3], T[1, 3], T[2, 3]
    for j in range(J.shape[1]):
        zx, zy, zz = Z[j, 0], Z[j, 1], Z[j, 2]
        if jt[j] == 0:
            rx, ry, rz = px - O[j, 0], py - O[j, 1], pz - O[j, 2]
            vx = zy * rz - zz * ry
            vy = zz * rx - zx * rz
            vz = zx * ry - zy * rx
            wx, wy, wz = zx, zy, zz
        else:
            vx, vy, vz = zx, zy, zz
            wx, wy, wz = 0.0, 0.0, 0.0
        if end:  # R^T v, R^T w
            J[0, j] = T[0, 0] * vx + T[1, 0] * vy + T[2, 0] * vz
            J[1, j] = T[0, 1] * vx + T[1, 1] * vy + T[2, 1] * vz
            J[2, j] = T[0, 2] * vx + T[1, 2] * vy + T[2, 2] * vz
            J[3, j] = T[0, 0] * wx + T[1, 0] * wy + T[2, 0] * wz
            J[4, j] = T[0, 1] * wx + T[1, 1] * wy + T[2, 1] * wz
            J[5, j] = T[0, 2] * wx + T[1, 2] * wy + T[2, 2] * wz
        else:
            J[0, j], J[1, j], J[2, j] = vx, vy, vz
            J[3, j], J[4, j], J[5, j] = wx, wy, wz


@kernel()
def _jacobian_one(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, end, J, T, Z, O):
    """J (6, n) <- the geometric Jacobian at q; T (4, 4), Z and O (n, 3) are scratch.

    Joint j moves about (R) or along (P) the axis z_j through o_j: z and origin of DH frame j
    in the modified convention (after link j), of frame j-1 in the standard one (before it).
    Column j is ``(z_j x (p - o_j), z_j)`` for R, ``(z_j, 0)`` for P, ``p`` the flange (or tool)
    origin; with ``end`` both halves are rotated into the flange (tool) frame."""
    _chain(q, a, ca, sa, dc, thc, jt, std, base, T, Z, O, True)
    if use_tool:
        _mul_right(T, tool)
    _jacobian_from(T, Z, O, jt, end, J)


#: Rows per block of the parallel Jacobian: each block allocates its scratch once (three small
#: allocations per pose cost about as much as a 7R Jacobian).
JACOBIAN_BLOCK = 256


@kernel(parallel=True)
def _jacobian_batch_parallel(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, end, out):
    n = a.shape[0]
    rows = q.shape[0]
    for b in prange((rows + JACOBIAN_BLOCK - 1) // JACOBIAN_BLOCK):
        T = np.empty((4, 4))
        Z = np.empty((n, 3))
        O = np.empty((n, 3))
        for i in range(b * JACOBIAN_BLOCK, min(rows, (b + 1) * JACOBIAN_BLOCK)):
            _jacobian_one(
                q[i], a, ca, sa, dc, thc, jt, std, base, tool, use_tool, end, out[i], T, Z, O
            )


@kernel()
def _jacobian_batch_serial(q, a, ca, sa, dc, thc, jt, std, base, tool, use_tool, end, out):
    n = a.shape[0]
    T = np.empty((4, 4))
    Z = np.empty((n, 3))
    O = np.empty((n, 3))
    for i in range(q.shape[0]):
        _jacobian_one(q[i], a, ca, sa, dc, thc, jt, std, base, tool, use_tool, end, out[i], T, Z, O)


def jacobian_batch(q, kin, use_tool, end, out):
    """Geometric Jacobian of ``q`` (N, n) into ``out`` (N, 6, n) (see :func:`_jacobian_one`)."""
    args = (*kin, use_tool, end)
    if q.shape[0] < PARALLEL_MIN_BATCH:
        _jacobian_batch_serial(q, *args, out)
        return
    run_batch(
        _jacobian_batch_parallel,
        _jacobian_batch_serial,
        q.shape[0],
        lambda i, j: (q[i:j], *args, out[i:j]),
    )
