"""The figures: the motion's links drawn as thick as the optimiser saw them."""

import numpy as np

from abc_traj.io import plots


def _drawn_links(monkeypatch, tmp_path, arm, link_radii_m):
    """The polygons of one motion.png (links and nothing else: no obstacles are given)."""
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, path: figures.append(fig) or path)
    q = np.linspace([-1.5, 0.0], [0.0, 0.5], 40)
    run = plots.Run("2R", np.linspace(0, 1, 40), q, np.zeros_like(q), arm.chain_points(q))
    plots.plot_motion(run, tmp_path / "motion.png", snapshots=5, link_radii_m=link_radii_m)
    (figure,) = figures
    return figure.axes[0].patches


def test_links_with_a_radius_are_drawn_as_capsules_and_lines_as_lines(monkeypatch, tmp_path, arm2):
    capsules = _drawn_links(monkeypatch, tmp_path, arm2, np.array([0.0125, 0.0]))
    assert len(capsules) == 5  # one per snapshot, link 1 only
    outline = capsules[0].get_xy()
    width = np.ptp(outline @ np.array([np.sin(1.5), np.cos(1.5)]))  # across link 1 at q1 = −1.5
    assert abs(width - 0.025) < 1e-3
    assert len(_drawn_links(monkeypatch, tmp_path, arm2, None)) == 0
