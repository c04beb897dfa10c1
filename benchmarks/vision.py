"""Vision speed: the detection pipeline in frames/s, and find_blobs beside bare OpenCV.

Run: ``python benchmarks/vision.py``. Prints a table; no assertions (speed goals live in
the README: >= 250 fps at 640 x 480, find_blobs within 1.2x of the bare OpenCV chain).

The pipeline is one frame's colour threshold (BGR -> HSV, the three PEPPER_HSV colours) ->
clean-up (opening + closing, 5 x 5 ellipse) -> connected components -> per-blob moments,
centroid (eq. 29) and orientation. "bare OpenCV" is the same chain on the same mask written
directly with cv2 calls and no checks or Blob objects. Frames are synthetic (seeded).
"""

from __future__ import annotations

import math
import time

import cv2

import labkit.vision as lv
from labkit.vision.synthetic import pepper_scene

RESOLUTIONS = [(640, 480), (1280, 720), (1920, 1080)]
N_PEPPERS = 8
MIN_TIME_S = 1.0
KERNEL = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))


def best_times(fns, min_time=MIN_TIME_S, repeats=15):
    """Seconds per call of each function: the best of ``repeats`` rounds.

    The functions are timed in alternation, round after round, so that load from other
    processes on a shared machine hits them alike; the minimum over rounds is the least
    disturbed estimate.
    """
    calls = []
    for fn in fns:
        fn()
        t0, n = time.perf_counter(), 0
        while time.perf_counter() - t0 < 0.05:
            fn()
            n += 1
        calls.append(max(1, int(min_time / repeats / ((time.perf_counter() - t0) / n))))
    best = [math.inf] * len(fns)
    for _ in range(repeats):
        for k, fn in enumerate(fns):
            t = time.perf_counter()
            for _ in range(calls[k]):
                fn()
            best[k] = min(best[k], (time.perf_counter() - t) / calls[k])
    return best


def pipeline(img):
    mask = lv.clean_mask(lv.pepper_mask(img))
    return lv.find_blobs(mask, min_area=50)


def bare_opencv(mask):
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8, ltype=cv2.CV_32S)
    out = []
    for i in range(1, n):
        x, y, w, h, a = stats[i]
        if a < 50:
            continue
        m = cv2.moments(cv2.compare(labels[y : y + h, x : x + w], i, cv2.CMP_EQ), True)
        out.append(
            (
                m["m10"] / m["m00"] + x,
                m["m01"] / m["m00"] + y,
                0.5 * math.atan2(2 * m["mu11"], m["mu20"] - m["mu02"]),
            )
        )
    return out


def main():
    print(
        f"OpenCV {cv2.__version__}, cv2.getNumThreads() = {cv2.getNumThreads()}, "
        f"{N_PEPPERS} peppers per frame"
    )
    print(
        f"{'resolution':>11} | {'pipeline fps':>12} | {'find_blobs ms':>13} | "
        f"{'bare OpenCV ms':>14} | {'ratio':>5}"
    )
    print("-" * 70)
    for w, h in RESOLUTIONS:
        img, truth = pepper_scene(w, h, n=N_PEPPERS, seed=w)
        assert len(pipeline(img)) == N_PEPPERS
        mask = lv.clean_mask(lv.pepper_mask(img))
        (t_pipe,) = best_times([lambda: pipeline(img)])
        t_fb, t_cv = best_times(
            [lambda: lv.find_blobs(mask, min_area=50), lambda: bare_opencv(mask)]
        )
        print(
            f"{w:>5} x {h:<4} | {1 / t_pipe:>12.0f} | {t_fb * 1e3:>13.3f} | "
            f"{t_cv * 1e3:>14.3f} | {t_fb / t_cv:>5.2f}"
        )


if __name__ == "__main__":
    main()
