"""Figures: every function draws on given or new axes, labels units, checks input."""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.colors import to_rgb

from tsfmpc import figure_eight, plotting, simulate
from tsfmpc.controllers import TSFMPC, TaylorMPC


@pytest.fixture(scope="module")
def run():
    ctrl = TSFMPC(h=0.1)
    res = simulate(ctrl, figure_eight(), [0.0, 2.0, np.pi / 4], t_final=3.0, dt=1e-2)
    return ctrl, res


@pytest.mark.parametrize(
    ("draw", "n_axes"),
    [
        (plotting.plot_positions, 2),
        (plotting.plot_errors, 3),
        (plotting.plot_inputs, 2),
    ],
)
def test_time_series_figures_label_units(run, draw, n_axes):
    _, res = run
    axes = draw(res)
    assert axes.shape == (n_axes,)
    assert all("[" in ax.get_ylabel() for ax in axes)
    assert axes[-1].get_xlabel() == "t [s]"


def test_compensator_activity_shows_the_recorded_activations(run):
    ctrl, res = run
    axes = plotting.plot_compensator_activity(res, ctrl)
    image = axes[2].get_images()[0].get_array()
    assert image.shape == (15, len(res.t) - 1)  # 3 channels x 5 rules, per sample
    assert image.min() >= 0.0
    assert image.max() <= 1.0
    # every sample fires some rule of every channel (complete rule base)
    np.testing.assert_array_less(0.0, image.reshape(3, 5, -1).max(axis=1))


def test_compensator_activity_refuses_a_batch(run):
    ctrl, _ = run
    batch = simulate(ctrl, figure_eight(), [[0, 2, 0], [0, 1, 0]], t_final=0.2, dt=1e-2)
    with pytest.raises(ValueError, match="one-robot run"):
        plotting.plot_compensator_activity(batch, ctrl)


def test_path_figure_on_given_axes(run):
    import matplotlib.pyplot as plt

    _, res = run
    _, ax = plt.subplots()
    assert plotting.plot_path(res, ax=ax) is ax
    assert ax.get_xlabel() == "x [m]"
    with pytest.raises(ValueError, match="must hold 3 Axes"):
        plotting.plot_errors(res, axes=[ax])


def test_animate_writes_a_gif_of_a_batch(tmp_path):
    """300 robots: one collection each for triangles and trails, every frame."""
    from PIL import Image

    import tsfmpc
    from tsfmpc.plotting import animate

    ref = tsfmpc.figure_eight()
    q0 = ref(0.0).q + np.random.default_rng(1).normal(scale=0.5, size=(300, 3))
    res = tsfmpc.simulate(tsfmpc.TaylorMPC(h=0.1), ref, q0, t_final=2.0, dt=0.02)
    path = animate(res, tmp_path / "batch.gif", frames=30, size=3.0, dpi=60)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["batch.gif"]  # no temp
    with Image.open(path) as image:
        assert image.n_frames == 30
        assert image.size == (180, 180)
        image.seek(0)
        first = np.asarray(image.convert("RGB"))
        image.seek(29)
        last = np.asarray(image.convert("RGB"))
    assert (first != last).any()  # the robots moved and the clock ran


def test_animate_refuses_what_it_cannot_write(tmp_path):
    import tsfmpc
    from tsfmpc.plotting import animate

    res = tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), [5.5, 0, 1.6], t_final=0.2, dt=0.05
    )
    with pytest.raises(ValueError, match=r"must end in \.gif or \.mp4"):
        animate(res, tmp_path / "a.png")
    with pytest.raises(ValueError, match="`frames` must be a positive integer"):
        animate(res, tmp_path / "a.gif", frames=0)
    with pytest.raises(ValueError, match="`trail` must be >= 0"):
        animate(res, tmp_path / "a.gif", trail=-1.0)
    assert list(tmp_path.iterdir()) == []


def test_plot_path_marks_both_ways_of_a_robot_that_backs_up():
    """Maneuver 1's start: the robot backs up, then returns on the same line."""
    res = simulate(
        TaylorMPC(h=0.1), figure_eight(), [0, 2, np.pi / 4], t_final=5, dt=0.01
    )
    assert (res.u[:, 0] < 0).any()  # it does back up
    ax = plotting.plot_path(res)
    robot = ax.get_lines()[2].get_color()  # reference, reference start, robot
    ways = set()
    for arrow in ax.texts:
        if tuple(arrow.arrow_patch.get_facecolor()[:3]) != to_rgb(robot):
            continue
        (x0, y0), (x1, y1) = arrow.xyann, arrow.xy
        k = np.argmin(np.hypot(res.q[:, 0] - x0, res.q[:, 1] - y0))
        heading = res.q[k, 2]
        ways.add(np.sign((x1 - x0) * np.cos(heading) + (y1 - y0) * np.sin(heading)))
    assert ways == {-1.0, 1.0}
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert {"reference start", "start", "end"} <= set(labels)
    plt.close(ax.figure)


def test_overlaid_paths_share_one_legend_entry_per_label(run):
    _, res = run
    other = simulate(
        TaylorMPC(h=0.1), figure_eight(), [0.0, 1.0, 0.0], t_final=3.0, dt=1e-2
    )
    ax = plotting.plot_path(res, label="TS-FMPC")
    plotting.plot_path(other, ax=ax, label="TaylorMPC")
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert sorted(texts) == sorted(set(texts))
    assert {"TS-FMPC", "TaylorMPC", "start", "end", "reference start"} <= set(texts)
    # each robot's entry keeps its own colour
    lines = dict(zip(texts, ax.get_legend().get_lines(), strict=True))
    assert lines["TS-FMPC"].get_color() != lines["TaylorMPC"].get_color()


def test_paper_path_figures_note_the_unbounded_start():
    """Figs. 8/9 say on the figure that the robot jumps (the law is unbounded)."""
    from tsfmpc.paper import MANEUVERS
    from tsfmpc.plotting.paper import plot_maneuver

    m = MANEUVERS[1]
    res = simulate(TSFMPC(h=0.1), m.reference(), m.q0, t_final=2.0, dt=2e-3)
    positions, path, _ = plot_maneuver(m, res, 0.1, t_steady=1.0)
    for figure in (positions, path):
        title = figure.axes[0].get_title()
        assert "no input bound (as in the paper): the robot jumps 2" in title, title
        assert "|v| up to " in title
    # on the reference from its own start there is no jump, and no note
    calm = simulate(
        TSFMPC(h=0.1), m.reference(), m.reference()(0.0).q, t_final=2.0, dt=2e-3
    )
    _, path, _ = plot_maneuver(m, calm, 0.1, t_steady=1.0)
    assert "no input bound" not in path.axes[0].get_title()
