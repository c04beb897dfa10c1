"""An exported scene opened in headless Chromium: the arm is drawn (compared with an empty scene).

Chromium is Debian's package (``.ci/run`` installs it). Without it the test is skipped with the
reason, except in CI (``CI`` set), where it fails.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from labkit.viz import export_html, scene, set_view, show_arm
from labkit.viz.static import chromium_path, screenshot_html

SIZE = (640, 480)
#: A close view of the arm, so that it fills a good part of the picture.
EYE, TARGET = (0.75, -0.7, 0.3), (0.2, 0.0, 0.05)


@pytest.fixture(scope="module")
def chromium():
    exe = chromium_path()
    if exe is None:
        msg = (
            "no chromium on the PATH: the browser test needs Debian's chromium "
            "(apt-get install chromium)"
        )
        if os.environ.get("CI"):
            pytest.fail(msg + "; CI must run it (.ci/run installs chromium)")
        pytest.skip(msg)
    return exe


def _render(vis, tmp_path, name) -> np.ndarray:
    from PIL import Image

    png = screenshot_html(
        export_html(vis, tmp_path / f"{name}.html"), tmp_path / f"{name}.png", size=SIZE
    )
    with Image.open(png) as im:
        return np.asarray(im.convert("RGB")).astype(np.int16)


def _orange(img: np.ndarray) -> np.ndarray:
    """Pixels of the arm's orange links (0xED731F, shaded): red high, blue low, green between."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 120) & (r - b > 90) & (g > 0.25 * r) & (g < 0.8 * r)


@pytest.mark.slow
def test_exported_arm_is_drawn_by_a_real_browser(chromium, tmp_path, q_reach):
    empty = scene(live=False)
    arm = scene(live=False)
    show_arm(arm, q_reach)
    for vis in (empty, arm):
        set_view(vis, EYE, TARGET)
    img0, img1 = _render(empty, tmp_path, "empty"), _render(arm, tmp_path, "arm")
    assert img0.shape == img1.shape == (SIZE[1], SIZE[0], 3)
    # the empty scene rendered something (meshcat's sky gradient), so WebGL ran
    assert img0.std() > 5, "the empty scene is blank: WebGL did not render"
    o0, o1 = _orange(img0).mean(), _orange(img1).mean()
    assert o0 < 0.003, f"orange pixels in the empty scene: {o0:.4f}"
    assert o1 > 0.01, f"the arm's orange links cover only {o1:.4f} of the arm scene"
    # and they are where the arm stands: in the middle of the view, not at its edges
    ys, xs = np.nonzero(_orange(img1))
    h, w = img1.shape[:2]
    assert 0.2 * w < xs.mean() < 0.8 * w and 0.1 * h < ys.mean() < 0.9 * h
    changed = (np.abs(img1 - img0).max(axis=-1) > 40).mean()
    assert changed > 0.02, f"the arm changed only {changed:.4f} of the pixels"
