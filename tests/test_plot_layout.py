"""What the dashboard's charts and camera are built from: log axes, type sizes, camera framing."""

from __future__ import annotations

import re

import numpy as np
import pytest
from geometry import project

from app.charts.styles import ERROR_DECADES, FONT_PX, decade_label, log10_clipped, log_axis, style_html
from app.scene.arms import TITLE_STAGGER, arm_layout, camera_pose
from smc_core import SimConfig


def test_log_axes_name_each_decade_and_keep_the_end_ticks_inside():
    """Ticks sit on whole decades, each labelled as a power of ten (no "0" for 1e-6), and the range
    leaves room beyond the first and last tick (the top one never hides under the title)."""
    scale, axis = log_axis((-9, 1), "14px sans-serif", 50)
    assert axis["splits"] == [-9, -6, -3, 0]
    assert axis["values"] == ["10⁻⁹", "10⁻⁶", "10⁻³", "1"]
    assert scale["range"][0] < -9 and scale["range"][1] > 1 and scale["auto"] is False
    _, fine = log_axis((-6, 0), "14px sans-serif", 50)
    assert fine["values"] == ["10⁻⁶", "10⁻⁵", "10⁻⁴", "10⁻³", "10⁻²", "10⁻¹", "1"]
    assert decade_label(1) == "10" and decade_label(-12) == "10⁻¹²"


def test_log_values_are_clipped_to_the_axis_not_lost():
    """0, tiny and huge values are drawn at the axis edges (finite), the rest as log10 |x|."""
    y = log10_clipped(np.array([0.0, 1e-15, -1e-3, 2.0, 1e9]), ERROR_DECADES)
    assert np.all(np.isfinite(y))
    assert y.tolist() == pytest.approx([-9.0, -9.0, -3.0, np.log10(2.0), 1.0])


@pytest.mark.parametrize("presenter", [False, True])
def test_chart_type_is_at_least_14_css_px(presenter):
    """Titles and legends (DOM text, styled by CSS) and ticks (canvas) are 14 px or more; presenter
    view is larger still."""
    sizes = [int(v) for v in re.findall(r"font-size:(\d+)px", style_html(presenter))]
    assert sizes and min(sizes) >= 14 and FONT_PX[presenter] >= 14
    assert FONT_PX[True] > FONT_PX[False]


@pytest.mark.parametrize("aspect", [0.25, 0.6, 1.0, 1.6, 3.0])
def test_the_camera_frames_both_arms_in_any_canvas(aspect):
    """For the letter's path, both arms' bases, their paths and their titles project inside the
    canvas, from a narrow one (1000x700 with both panels docked leaves 172x700) to a wide one."""
    config = SimConfig()
    path = config.task.position(config.times()[::50])
    _, spacing, height = arm_layout(path)
    fov = np.radians(75.0)
    position, look_at = camera_pose(path, aspect, fov)
    raised = height * (1.0 + TITLE_STAGGER)  # the SMC's title stands above the USOSMO-SMC's
    points = [(0.0, 0.0, 0.0), (0.0, -spacing, 0.0), (0.0, 0.0, height), (0.0, -spacing, raised)]
    points += [p + np.array([0.0, y, 0.0]) for p in path[::20] for y in (0.0, -spacing)]
    for p in points:
        x, y = project(p, position, look_at, aspect, fov)
        assert abs(x) < 1.0 and abs(y) < 1.0, (p, x, y)


def test_the_phase_planes_band_lines_are_clipped_at_the_frame_not_drawn_along_it():
    """s = ±φ_b at lesson 2's width on its linear ±0.03 rad scale: each side of the band is drawn
    only inside the frame (|x|, |y| <= 1), ending on it, never along its top or bottom edge (V18)."""
    import numpy as np

    from app.charts.phase import SCALES, Scale, band_line

    kind, half = SCALES["linear ±0.03 rad"]
    scale = Scale(kind, half, 10.0)
    for offset in (0.05, -0.05):
        x, y = band_line(scale, offset)
        assert len(x) > 2 and np.all(np.abs(x) <= 1 + 1e-9) and np.all(np.abs(y) <= 1 + 1e-9)
        assert np.sum(np.isclose(np.abs(y), 1.0)) <= 1  # (one end on the frame, no run along it)
        assert np.isclose(max(np.abs(x).max(), np.abs(y).max()), 1.0)  # it reaches the frame
    assert len(band_line(scale, 10.0)[0]) == 0  # a band wider than the frame: nothing drawn
