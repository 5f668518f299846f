"""The planar TF buffer of tsfmpc.bags.tf: SE(2) algebra, chains, interpolation."""

from __future__ import annotations

import numpy as np
import pytest

from tsfmpc.angles import wrap_angle
from tsfmpc.bags import StampedPoses, StampedTransforms, Transforms
from tsfmpc.bags.tf import compose, invert

S = 10**9  # ns


def _random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.column_stack(
        (rng.uniform(-20, 20, (n, 2)), rng.uniform(-np.pi, np.pi, n))
    )


def _homogeneous(q: np.ndarray) -> np.ndarray:
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    m = np.zeros((*q.shape[:-1], 3, 3))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 2] = c, -s, q[..., 0]
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2] = s, c, q[..., 1]
    m[..., 2, 2] = 1.0
    return m


def test_compose_and_invert_are_the_matrix_products(rng: np.random.Generator) -> None:
    a, b = _random_poses(rng, 50), _random_poses(rng, 50)
    # 3x3 products of entries up to 20 m: a few ulp of 40 m
    np.testing.assert_allclose(
        _homogeneous(compose(a, b)), _homogeneous(a) @ _homogeneous(b), atol=1e-13
    )
    np.testing.assert_allclose(
        _homogeneous(invert(a)), np.linalg.inv(_homogeneous(a)), atol=1e-13
    )
    np.testing.assert_allclose(compose(invert(a), a), np.zeros((50, 3)), atol=1e-13)


def _edge(parent, child, stamps, poses, static=False) -> StampedTransforms:
    return StampedTransforms(
        parent, child, np.asarray(stamps, np.int64), np.asarray(poses, float), static
    )


def _tree() -> Transforms:
    """Return a tree: map -> odom (1 Hz), odom -> base_link (2 Hz), a laser."""
    return Transforms.from_edges(
        [
            _edge("map", "odom", [0, S, 2 * S], [[1, 0, 0], [2, 0, 0.5], [3, 1, 1.0]]),
            _edge(
                "odom", "base_link", [0, S // 2, S], [[0, 0, 0], [1, 0, 0], [2, 0, 0]]
            ),
            _edge("base_link", "laser", [0], [[0.1, 0.0, np.pi]], static=True),
        ]
    )


def test_a_chain_is_the_product_of_its_edges_interpolated_in_time() -> None:
    tree = _tree()
    t = np.array([0, S // 4, S // 2, 3 * S // 4, S])
    pose, covered = tree.lookup("map", "laser", t)
    assert covered.all()
    # map -> odom at t: (1 + t, 0, 0.5 t); odom -> base_link: (2 t, 0, 0)
    s = t / S
    expected = compose(
        compose(
            np.stack((1 + s, 0 * s, 0.5 * s), -1), np.stack((2 * s, 0 * s, 0 * s), -1)
        ),
        [0.1, 0.0, np.pi],
    )
    np.testing.assert_allclose(pose, expected, rtol=0, atol=1e-15)
    # the other way, and between two leaves through their common ancestor
    back, _ = tree.lookup("laser", "map", t)
    np.testing.assert_allclose(compose(back, pose), np.zeros((5, 3)), atol=1e-14)
    assert tree.connects("laser", "odom")
    assert tree.frames == ["base_link", "laser", "map", "odom"]


def test_times_outside_a_dynamic_edge_are_not_covered() -> None:
    tree = _tree()
    _, covered = tree.lookup("map", "base_link", np.array([-1, 0, S, S + 1]))
    np.testing.assert_array_equal(covered, [False, True, True, False])
    # the static edge alone covers every time
    _, covered = tree.lookup("base_link", "laser", np.array([-(10**12), 10**12]))
    assert covered.all()


def test_yaw_is_interpolated_the_short_way_across_pi() -> None:
    tree = Transforms.from_edges(
        [_edge("odom", "base_link", [0, S], [[0, 0, 3.0], [0, 0, -3.0]])]
    )
    pose, _ = tree.lookup("odom", "base_link", np.array([S // 2]))
    # from 3 rad to -3 rad through pi (0.28 rad), not through 0 (6 rad)
    assert wrap_angle(pose[0, 2]) == pytest.approx(np.pi, abs=1e-12)


def test_express_puts_poses_in_another_frame_and_leaves_out_uncovered_ones() -> None:
    tree = _tree()
    odom = StampedPoses(np.array([0, S, 3 * S]), np.zeros((3, 3)), "odom")
    with pytest.warns(UserWarning, match="1 of the 3 poses of the odometry fall"):
        in_map = tree.express(odom, "map", what="the odometry")
    np.testing.assert_array_equal(in_map.stamps, [0, S])
    np.testing.assert_allclose(in_map.poses, [[1, 0, 0], [2, 0, 0.5]], atol=1e-15)
    assert in_map.frame_id == "map"
    assert tree.express(odom, "odom") is odom  # already there
    with pytest.raises(ValueError, match="covers none of the 1 stamps"):
        tree.express(StampedPoses(np.array([5 * S]), np.zeros((1, 3))), "map")


@pytest.mark.parametrize(
    ("edges", "match"),
    [
        (
            [
                _edge("map", "base_link", [0], [[0, 0, 0]]),
                _edge("odom", "base_link", [0], [[0, 0, 0]]),
            ],
            "frame 'base_link' has several parents in the bag's TF \\('map', 'odom'\\)",
        ),
        (
            [_edge("a", "b", [0], [[0, 0, 0]]), _edge("b", "a", [0], [[0, 0, 0]])],
            "has a cycle through",
        ),
        (
            [
                _edge("odom", "base_link", [0], [[0, 0, 0]], static=True),
                _edge("odom", "base_link", [1], [[0, 0, 0]]),
            ],
            "both on /tf_static and on /tf",
        ),
    ],
)
def test_a_tf_that_is_not_a_tree_is_refused(edges, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Transforms.from_edges(edges)


def test_frames_that_do_not_connect_are_named() -> None:
    tree = Transforms.from_edges([_edge("odom", "base_link", [0], [[0, 0, 0]])])
    with pytest.raises(
        ValueError,
        match="does not connect frame 'map' to frame 'odom' \\(its transforms: "
        "odom -> base_link\\)",
    ):
        tree.lookup("map", "odom", np.array([0]))
    empty = Transforms({})
    assert not empty.connects("map", "odom")
    assert empty.describe() == "no transforms"
    with pytest.raises(ValueError, match="and the bag's TF does not connect them"):
        empty.express(StampedPoses(np.array([0]), np.zeros((1, 3)), "odom"), "map")
