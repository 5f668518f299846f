"""ROS 2 bags written and read by rosbags (the `ros` extra): no mocked messages."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

import tsfmpc
from tsfmpc import bags
from tsfmpc.cli import main

T0 = 1_700_000_000_123_456_789  # ns: a real epoch stamp with all its digits
#: a TurtleBot-scale figure-eight (<= 0.18 m/s) for 20 s, a pose every 0.1 s
REFERENCE = tsfmpc.figure_eight(amplitude=1.0, period=80.0)
TIMES = np.linspace(0.0, 20.0, 201)
STORE = get_typestore(Stores.ROS2_HUMBLE)


def _path(stamps=None, frame: str = "odom") -> bags.StampedPoses:
    stamps = T0 + np.round(TIMES * 1e9).astype(np.int64) if stamps is None else stamps
    return bags.StampedPoses(stamps, REFERENCE(TIMES).q, frame)


def _odometry(offset: float = 0.01) -> bags.StampedPoses:
    t = np.arange(0.0, 20.0 + 1e-9, 0.02)
    stamps = T0 + np.round(t * 1e9).astype(np.int64)
    return bags.StampedPoses(stamps, REFERENCE(t).q + [0.0, offset, 0.0], "odom")


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_round_trip_gives_identical_stamps_and_poses(
    tmp_path: Path, storage: str
) -> None:
    path, odom = _path(frame="map"), _odometry()
    commands = bags.StampedCommands(
        odom.stamps[:3], np.array([[0.1, 0.2], [0.0, -1.0], [3.0, 4.0]])
    )
    out = bags.write_bag(
        tmp_path / "run", path=path, odometry=odom, commands=commands, storage=storage
    )
    run = bags.read_bag(out)
    np.testing.assert_array_equal(run.path.stamps, path.stamps)
    np.testing.assert_array_equal(run.odometry.stamps, odom.stamps)
    np.testing.assert_array_equal(
        run.path.poses[:, :2], path.poses[:, :2]
    )  # bit for bit
    # the yaw goes through a quaternion and atan2: a few ulp
    np.testing.assert_allclose(
        run.path.poses[:, 2], path.poses[:, 2], rtol=0, atol=1e-15
    )
    np.testing.assert_array_equal(run.commands.stamps, commands.stamps)
    np.testing.assert_array_equal(run.commands.commands, commands.commands)
    assert run.path.frame_id == "map"
    assert run.odometry.frame_id == "odom"
    assert run.clock == "header"
    # the odometry's transform, as a driver publishes it
    pose, covered = run.transforms.lookup("odom", "base_link", odom.stamps)
    assert covered.all()
    np.testing.assert_array_equal(pose[:, :2], odom.poses[:, :2])
    # what ros2 bag play reads: the metadata and one storage file named for the bag
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["metadata.yaml", f"run.{'db3' if storage == 'sqlite3' else 'mcap'}"]
    )
    assert not list(tmp_path.glob(".*"))  # no staging left behind


def test_messages_are_rep_103_frames(tmp_path: Path) -> None:
    odom = bags.StampedPoses(
        np.array([T0, T0 + 1]), np.array([[1.0, 2.0, 0.5], [1.0, 2.0, -3.0]])
    )
    out = bags.write_bag(
        tmp_path / "b",
        odometry=odom,
        twists=np.array([[0.3, -0.7]]),
        commands=bags.StampedCommands(np.array([T0]), np.array([[0.3, -0.7]])),
    )
    with Reader(out) as reader:
        msgs = {
            c.topic: STORE.deserialize_cdr(raw, c.msgtype)
            for c, _, raw in reader.messages()
        }
    twist = msgs["/cmd_vel"]
    assert (twist.linear.x, twist.angular.z) == (0.3, -0.7)
    assert (twist.linear.y, twist.linear.z, twist.angular.x, twist.angular.y) == (
        0,
    ) * 4
    o = msgs["/odom"]  # the last of the two (same topic)
    q = o.pose.pose.orientation
    assert (q.x, q.y) == (0.0, 0.0)
    assert np.arctan2(2 * q.w * q.z, 1 - 2 * q.z**2) == pytest.approx(-3.0, abs=1e-15)
    assert o.child_frame_id == "base_link"
    assert (o.twist.twist.linear.x, o.twist.twist.angular.z) == (0.3, -0.7)


def test_evaluate_a_recorded_run(tmp_path: Path) -> None:
    odom = _odometry(offset=0.01)
    out = bags.write_bag(tmp_path / "run", path=_path(), odometry=odom)
    with pytest.warns(UserWarning, match="has no topic '/cmd_vel'.*no commands read"):
        record = bags.evaluate_bag(out)
    # no commands recorded, and the record says so
    assert record.metadata["commands"] is False
    assert record.metadata["frame_id"] == "odom"
    # the path is a spline in time through its poses: 1 cm to the left of it
    # everywhere, up to the spline's interpolation error (< 1e-6 m here)
    e = np.hypot(record.e[:, 0], record.e[:, 1])
    np.testing.assert_allclose(e, 0.01, atol=1e-6)
    assert record.t[0] == 0.0
    assert record.t[-1] == pytest.approx(20.0, abs=1e-9)
    assert float(tsfmpc.summarize(record).rmse_position) == pytest.approx(
        0.01, abs=1e-6
    )


def test_path_without_stamps_is_timed_by_the_feasible_profile(tmp_path: Path) -> None:
    flat = _path(stamps=np.zeros(len(TIMES), dtype=np.int64))
    reference, origin = bags.path_reference(
        flat, limits=tsfmpc.TURTLEBOT3_BURGER, accel_max=0.5
    )
    assert origin is None
    assert isinstance(reference, tsfmpc.PathReference)
    with pytest.raises(ValueError, match="no usable stamps"):
        bags.path_reference(flat)


def test_track_writes_commands_that_reproduce_the_simulation(tmp_path: Path) -> None:
    source = bags.write_bag(tmp_path / "in", path=_path(), odometry=_odometry(0.05))
    controller = tsfmpc.TaylorMPC(h=0.2, period=0.02)
    result = bags.track_bag(
        source, tmp_path / "out", controller, limits=tsfmpc.TURTLEBOT3_BURGER
    )
    run = bags.read_bag(tmp_path / "out")
    assert len(run.commands.stamps) == len(result.u)
    np.testing.assert_array_equal(run.commands.commands, result.u)
    np.testing.assert_array_equal(run.odometry.stamps[0], T0)
    np.testing.assert_array_equal(run.odometry.poses[:, :2], result.q[:, :2])
    # evaluating the written run gives the simulation's own metrics
    record = bags.evaluate_bag(tmp_path / "out")
    np.testing.assert_allclose(record.e, result.e, rtol=0, atol=1e-12)
    assert tsfmpc.control_energy(record) == pytest.approx(
        float(tsfmpc.control_energy(result)), rel=1e-12
    )
    # from 5 cm off the path; the law's lateral error decays only at the rate
    # |omega_r| (0.1-0.3 rad/s on this slow curve): measured 4.2 mm over [10, 20] s
    assert float(tsfmpc.summarize(result, t_start=10.0).rmse_position) < 0.01
    with pytest.raises(FileExistsError, match="overwrite"):
        bags.track_bag(source, tmp_path / "out", controller)


def _write_raw(
    folder: Path,
    messages: list[tuple[str, str, object, int]],
    *,
    storage: str = "sqlite3",
    store=STORE,
) -> Path:
    """Write `messages` ``(topic, type, message, log time)`` as a recorder does."""
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    with Writer(folder, version=9, storage_plugin=plugin) as writer:
        conns: dict[str, object] = {}
        for topic, msgtype, msg, stamp in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
            writer.write(conns[topic], stamp, store.serialize_cdr(msg, msgtype))
    return folder


def _path_msg(n: int) -> object:
    t = STORE.types
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="map"
    )
    pose = t["geometry_msgs/msg/Pose"](
        position=t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
        orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )
    poses = [t["geometry_msgs/msg/PoseStamped"](header=header, pose=pose)] * n
    return t[bags.PATH](header=header, poses=poses)


@pytest.mark.parametrize(
    ("kind", "match"),
    [
        ("missing topic", "no topic '/plan' .*choose the path topic with `path_topic`"),
        ("wrong type", "carries geometry_msgs/msg/Twist, expected nav_msgs/msg/Path"),
        ("empty path", "at least 2 poses, got 0"),
        ("one pose", "at least 2 poses, got 1"),
        ("path stamps go back", "must increase strictly"),
        ("odometry stamps go back", "stamps of the poses on '/odom' must increase"),
        ("not a bag", "not a readable ROS 2 bag"),
    ],
)
@pytest.mark.filterwarnings("ignore:.*has no topic '/(cmd_vel|odom)'")
def test_malformed_bags_get_clear_errors(tmp_path: Path, kind: str, match: str) -> None:
    folder = tmp_path / "bad"
    if kind == "missing topic":
        bags.write_bag(folder, odometry=_odometry())
    elif kind == "wrong type":
        bags.write_bag(
            folder,
            commands=bags.StampedCommands(np.array([T0]), np.zeros((1, 2))),
            cmd_topic="/plan",
        )
    elif kind == "empty path":
        _write_raw(folder, [("/plan", bags.PATH, _path_msg(0), T0)])
    elif kind == "one pose":
        _write_raw(folder, [("/plan", bags.PATH, _path_msg(1), T0)])
    elif kind == "path stamps go back":
        stamps = T0 + np.round(TIMES * 1e9).astype(np.int64)
        stamps[5] = stamps[3]
        bags.write_bag(folder, path=_path(stamps), odometry=_odometry())
    elif kind == "odometry stamps go back":
        odom = _odometry()
        stamps = odom.stamps.copy()
        stamps[7] = stamps[2]
        # written out of order on purpose: the writer sorts by log time, the
        # header stamps are what must increase
        bags.write_bag(
            folder, path=_path(), odometry=bags.StampedPoses(stamps, odom.poses)
        )
    else:
        folder.mkdir()
        (folder / "metadata.yaml").write_text("not: a bag\n")
    with pytest.raises(ValueError, match=match):
        bags.evaluate_bag(folder)


# a warning reaches the user as one line on stderr (pytest's filter makes
# warnings errors; the command line's own filters are the defaults)
@pytest.mark.filterwarnings("always::UserWarning")
def test_cli_evaluate_and_track(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    source = bags.write_bag(tmp_path / "in", path=_path(), odometry=_odometry(0.05))
    assert main(["evaluate", str(source), "--out", str(tmp_path / "report")]) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out)
    assert report["rmse_position_m"] == pytest.approx(0.05, abs=1e-6)
    # a constant 5 cm offset: mean(e_x^2) + mean(e_y^2) = 0.05^2
    assert report["rmse_e_x_m"] ** 2 + report["rmse_e_y_m"] ** 2 == pytest.approx(
        0.05**2, rel=1e-4
    )
    # no /cmd_vel: a warning in flag terms, no energy, no flat zero figure
    assert report["control_energy"] is None
    assert (report["frame_id"], report["clock"]) == ("odom", "header")
    assert captured.err.splitlines() == [
        f"tsfmpc: warning: bag {str(source)!r} has no topic '/cmd_vel' (it has no "
        "topic of type geometry_msgs/msg/Twist or geometry_msgs/msg/TwistStamped; "
        "all its topics: /odom, /plan, /tf): no commands read"
    ]
    assert {p.name for p in (tmp_path / "report").iterdir()} == {
        "manifest.json",
        "metrics.json",
        "path.png",
        "errors.png",
    }
    out = tmp_path / "cmd.bag"
    argv = [
        "track",
        str(source),
        "--out",
        str(out),
        "--rate",
        "50",
        "--storage",
        "mcap",
        "--cmd-type",
        "TwistStamped",
    ]
    assert main(argv) == 0
    tracked = json.loads(capsys.readouterr().out)
    assert tracked["rmse_position_m"] < 0.05  # it converged from 5 cm
    with Reader(out) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
    assert types == {
        "/plan": bags.PATH,
        "/odom": bags.ODOMETRY,
        "/tf": bags.TF,
        "/cmd_vel": bags.TWIST_STAMPED,
    }
    for clock in ("header", "receive"):  # a bag tsfmpc wrote: the clocks agree
        assert main(["evaluate", str(out), "--t-start", "10", "--clock", clock]) == 0
        late = json.loads(capsys.readouterr().out)
        assert late["rmse_position_m"] < 0.01
        assert late["control_energy"] > 0.0
    # refused: an existing output, a missing topic, a bad rate, in flag terms
    assert main(argv) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["evaluate", str(source), "--path-topic", "/nope"]) == 2
    err = capsys.readouterr().err
    assert "has no topic '/nope' (its path topics: '/plan' (nav_msgs/msg/Path)" in err
    assert err.rstrip().endswith("choose the path topic with `--path-topic`")
    assert "path_topic" not in err
    assert (
        main(["track", str(source), "--out", str(tmp_path / "x"), "--rate", "0"]) == 2
    )
    assert "--rate" in capsys.readouterr().err
    argv = ["track", str(source), "--out", str(tmp_path / "k"), "--controller", "lqr"]
    assert main([*argv, "--h", "0.5"]) == 2
    assert "`--h` does not apply to the lqr controller" in capsys.readouterr().err


@pytest.mark.filterwarnings("ignore:.*has no topic '/cmd_vel'")
def test_a_bag_write_killed_midway_leaves_the_old_bag_intact(
    tmp_path: Path, kill_while_running
) -> None:
    good = bags.write_bag(tmp_path / "run", path=_path(), odometry=_odometry())
    # a writer replacing it is killed while it writes its messages
    marker = tmp_path / "writing"
    code = f"""
        import pathlib, time, numpy as np
        from rosbags.rosbag2 import Writer
        from tsfmpc import bags
        write = Writer.write
        count = [0]
        def slow_write(self, *args):
            count[0] += 1
            if count[0] == 500:
                pathlib.Path({str(marker)!r}).touch()
                time.sleep(60)
            write(self, *args)
        Writer.write = slow_write
        odom = bags.StampedPoses(np.arange(100000) * 10**7, np.zeros((100000, 3)))
        bags.write_bag({str(good)!r}, odometry=odom, tf_topic=None, overwrite=True)
    """
    kill_while_running(code, marker, timeout=120.0)
    run = bags.read_bag(good)  # the old bag, whole
    assert len(run.odometry.stamps) == len(_odometry().stamps)
    np.testing.assert_array_equal(run.path.stamps, _path().stamps)
    assert (tmp_path / ".run.partial").exists()  # the half-written one, hidden
    # the next write clears it and completes
    bags.write_bag(good, path=_path(), overwrite=True)
    assert not (tmp_path / ".run.partial").exists()
    assert bags.read_bag(good, odom_topic=None).odometry is None


def test_timed_path_edge_cases_are_named() -> None:
    two = bags.StampedPoses(np.array([T0, T0 + 10**9]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="at least 3 poses"):
        bags.path_reference(two)
    # poses that face against the way the stamps move them: driven backwards
    t = np.array([0.0, 1.0, 2.0, 3.0])
    backwards = bags.StampedPoses(
        T0 + np.round(t * 1e9).astype(np.int64),
        np.column_stack((-0.2 * t, 0 * t, 0 * t + 1e-3)),  # yaw ~0, moving to -x
    )
    with pytest.warns(UserWarning, match="face against their direction"):
        reference, _ = bags.path_reference(backwards)
    assert reference(1.0).q[2] == pytest.approx(np.pi)


def test_track_checks_its_numbers_before_reading(tmp_path: Path) -> None:
    for kwargs, match in (({"rate": 0.0}, "rate"), ({"steps_per_sample": 0}, "steps")):
        with pytest.raises(ValueError, match=match):
            bags.track_bag(
                tmp_path / "none", tmp_path / "out", tsfmpc.Kanayama(), **kwargs
            )


def test_a_missing_extra_is_named_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    # as on a machine without the `ros` extra: importing rosbags fails
    import tsfmpc._optional as optional

    real = optional.importlib.import_module

    def without_rosbags(name: str):
        if name.startswith("rosbags"):
            raise ImportError(f"No module named {name!r}")
        return real(name)

    monkeypatch.setattr(optional.importlib, "import_module", without_rosbags)
    assert main(["evaluate", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [
        "tsfmpc evaluate: error: reading and writing ROS 2 bags needs the optional "
        "package rosbags: pip install 'tsfmpc[ros]'"
    ]


# --- recordings as Nav2 writes them ------------------------------------------
#
# A TurtleBot simulation under Nav2 with use_sim_time: every header is on the
# simulator's clock (from 120 s), the recorder logs on the wall clock (1.8e9 s
# later) and the simulation runs at 0.9 of real time. /odom (50 Hz) in `odom`,
# the driver's odom -> base_link and the localizer's map -> odom (10 Hz) on
# /tf, a sensor on /tf_static, /amcl_pose in `map`, the planner's /plan in
# `map` (every stamp the planning time), and /cmd_vel at 20 Hz: a Twist (no
# header, Humble) or a TwistStamped stamped with the node's clock (Jazzy's
# controller_server stamps it with now(), its frame the robot's base frame).

SIM0 = 120 * 10**9
WALL0 = 1_765_000_000_123_456_789
RTF = 0.9
WAYPOINTS = np.array([[0, 0], [1.0, 0], [2.0, 0.5], [2.0, 1.5], [1.0, 2.0], [0, 2.0]])
LIMITS = tsfmpc.TURTLEBOT3_BURGER
ODOM_TIMES = SIM0 + np.arange(1000, dtype=np.int64) * 20_000_000  # 50 Hz, 20 s
COMMAND_TIMES = SIM0 + 10_000_000 + np.arange(400, dtype=np.int64) * 50_000_000
COMMANDS = np.column_stack(
    (0.2 + 0.05 * np.sin(np.arange(400) / 7), 0.3 * np.cos(np.arange(400) / 5))
)


def _wall(sim: np.ndarray) -> np.ndarray:
    return WALL0 + np.round((np.asarray(sim) - SIM0) / RTF).astype(np.int64)


def _map_odom(sim: np.ndarray) -> np.ndarray:
    """Return the localizer's map -> odom: 9-14 m away, drifting linearly."""
    s = (np.asarray(sim) - SIM0) / 1e9
    return np.stack((9.0 + 0.2 * s, -4.0 + 0.1 * s, 0.4 + 0.02 * s), -1)


def _truth_in_map() -> np.ndarray:
    """Return the robot's pose in `map`: 2 cm left of the plan's profile."""
    planned = tsfmpc.feasible_path(WAYPOINTS, LIMITS, accel_max=0.5)
    q = planned((ODOM_TIMES - ODOM_TIMES[0]) / 1e9).q
    left = np.stack((-np.sin(q[:, 2]), np.cos(q[:, 2]), 0 * q[:, 2]), -1)
    return q + 0.02 * left


def _msg(store, name: str, **fields):
    return store.types[name](**fields)


def _header(store, stamp: int, frame: str):
    sec, nanosec = divmod(int(stamp), 10**9)
    return _msg(
        store,
        "std_msgs/msg/Header",
        stamp=_msg(store, "builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec),
        frame_id=frame,
    )


def _geometry(store, pose, quaternion=None):
    x, y, yaw = (float(c) for c in pose)
    qx, qy, qz, qw = quaternion or (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))
    position = _msg(store, "geometry_msgs/msg/Point", x=x, y=y, z=0.0)
    vector = _msg(store, "geometry_msgs/msg/Vector3", x=x, y=y, z=0.0)
    q = _msg(store, "geometry_msgs/msg/Quaternion", x=qx, y=qy, z=qz, w=qw)
    return position, vector, q


def _transform(store, stamp: int, parent: str, child: str, pose):
    _, translation, rotation = _geometry(store, pose)
    return _msg(
        store,
        "geometry_msgs/msg/TransformStamped",
        header=_header(store, stamp, parent),
        child_frame_id=child,
        transform=_msg(
            store,
            "geometry_msgs/msg/Transform",
            translation=translation,
            rotation=rotation,
        ),
    )


def _nav2_bag(
    folder: Path,
    *,
    storage: str = "mcap",
    store=STORE,
    cmd_type: str = "Twist",
    map_odom: bool = True,
    odom_topic: str = "/odom",
    bad_quaternion: tuple[float, float, float, float] | None = None,
    sim_clock: bool = False,
    pose_stamped: bool = False,
    seed: int = 7,
) -> Path:
    """Write the recording as ros2 bag record does (log time = receive time)."""
    rng = np.random.default_rng(seed)
    truth = _truth_in_map()
    odom = tsfmpc.bags.tf.compose(tsfmpc.bags.tf.invert(_map_odom(ODOM_TIMES)), truth)
    # received 3-4 ms after the stamp (wall clock), commands after 1 ms
    odom_receive = _wall(ODOM_TIMES) + 3_000_000 + rng.integers(0, 10**6, 1000)
    messages: list[tuple[int, str, str, object]] = []
    covariance = np.zeros(36)
    zero = _msg(store, "geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=0.0)
    twist = _msg(store, "geometry_msgs/msg/Twist", linear=zero, angular=zero)
    for k, (stamp, received) in enumerate(zip(ODOM_TIMES, odom_receive, strict=True)):
        position, _, q = _geometry(store, odom[k])
        if bad_quaternion is not None and k == 3:
            q = _msg(
                store,
                "geometry_msgs/msg/Quaternion",
                **dict(zip("xyzw", bad_quaternion, strict=True)),
            )
        pose = _msg(store, "geometry_msgs/msg/Pose", position=position, orientation=q)
        messages.append(
            (
                int(received),
                odom_topic,
                bags.ODOMETRY,
                _msg(
                    store,
                    bags.ODOMETRY,
                    header=_header(store, stamp, "odom"),
                    child_frame_id="base_link",
                    pose=_msg(
                        store,
                        "geometry_msgs/msg/PoseWithCovariance",
                        pose=pose,
                        covariance=covariance,
                    ),
                    twist=_msg(
                        store,
                        "geometry_msgs/msg/TwistWithCovariance",
                        twist=twist,
                        covariance=covariance,
                    ),
                ),
            )
        )
        tf = [_transform(store, stamp, "odom", "base_link", odom[k])]
        messages.append(
            (int(received), "/tf", bags.TF, _msg(store, bags.TF, transforms=tf))
        )
        position, _, q = _geometry(store, truth[k])
        pose = _msg(store, "geometry_msgs/msg/Pose", position=position, orientation=q)
        amcl_type = bags.POSE_STAMPED if pose_stamped else bags.POSE_WITH_COVARIANCE
        amcl = _msg(
            store,
            amcl_type,
            header=_header(store, stamp, "map"),
            pose=pose
            if pose_stamped
            else _msg(
                store,
                "geometry_msgs/msg/PoseWithCovariance",
                pose=pose,
                covariance=covariance,
            ),
        )
        messages.append((int(received) + 5_000_000, "/amcl_pose", amcl_type, amcl))
    if map_odom:  # 10 Hz, from before the first odometry to after the last
        localized = SIM0 - 10**8 + np.arange(202, dtype=np.int64) * 10**8
        for stamp, pose in zip(localized, _map_odom(localized), strict=True):
            tf = [_transform(store, stamp, "map", "odom", pose)]
            messages.append(
                (
                    int(_wall(stamp)) + 2_000_000,
                    "/tf",
                    bags.TF,
                    _msg(store, bags.TF, transforms=tf),
                )
            )
    scan = [_transform(store, SIM0, "base_link", "base_scan", (-0.032, 0.0, 0.0))]
    messages.append(
        (int(_wall(SIM0)), "/tf_static", bags.TF, _msg(store, bags.TF, transforms=scan))
    )
    path_pose = [
        _msg(
            store,
            "geometry_msgs/msg/PoseStamped",
            header=_header(store, SIM0, "map"),
            pose=_msg(
                store,
                "geometry_msgs/msg/Pose",
                position=_geometry(store, (*p, 0.0))[0],
                orientation=_geometry(store, (*p, 0.0))[2],
            ),
        )
        for p in WAYPOINTS
    ]
    plan = _msg(store, bags.PATH, header=_header(store, SIM0, "map"), poses=path_pose)
    messages.append((int(_wall(SIM0)) + 1, "/plan", bags.PATH, plan))
    for stamp, (v, w) in zip(COMMAND_TIMES, COMMANDS, strict=True):
        command = _msg(
            store,
            "geometry_msgs/msg/Twist",
            linear=_msg(store, "geometry_msgs/msg/Vector3", x=float(v), y=0.0, z=0.0),
            angular=_msg(store, "geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=float(w)),
        )
        msgtype = bags.TWIST
        if cmd_type == "TwistStamped":
            msgtype = bags.TWIST_STAMPED
            command = _msg(
                store, msgtype, header=_header(store, stamp, "base_link"), twist=command
            )
        messages.append((int(_wall(stamp)) + 1_000_000, "/cmd_vel", msgtype, command))
    if sim_clock:  # the simulator's /clock at 100 Hz, received 0.5 ms later
        for stamp in SIM0 + np.arange(2000, dtype=np.int64) * 10**7:
            sec, nanosec = divmod(int(stamp), 10**9)
            time = _msg(store, "builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
            messages.append(
                (
                    int(_wall(stamp)) + 500_000,
                    "/clock",
                    "rosgraph_msgs/msg/Clock",
                    _msg(store, "rosgraph_msgs/msg/Clock", clock=time),
                )
            )
    messages.sort(key=lambda m: m[0])
    return _write_raw(
        folder,
        [(topic, msgtype, msg, received) for received, topic, msgtype, msg in messages],
        storage=storage,
        store=store,
    )


def _energy_from_raw_messages() -> float:
    """Return int (v^2 + omega^2) dt of the commands, on the sim clock.

    Each held from its send time, sampled at the odometry stamps (as a record
    holds them).
    """
    energy = 0.0
    for k in range(len(ODOM_TIMES) - 1):
        sent = np.nonzero(ODOM_TIMES[k] >= COMMAND_TIMES)[0]
        if len(sent):
            v, w = COMMANDS[sent[-1]]
            energy += (v * v + w * w) * (ODOM_TIMES[k + 1] - ODOM_TIMES[k]) / 1e9
    return energy


@pytest.mark.parametrize(
    ("storage", "cmd_type", "store"),
    [
        ("mcap", "Twist", Stores.ROS2_HUMBLE),
        ("sqlite3", "Twist", Stores.ROS2_JAZZY),
        ("mcap", "TwistStamped", Stores.ROS2_JAZZY),
        ("sqlite3", "TwistStamped", Stores.ROS2_HUMBLE),
    ],
)
def test_a_nav2_sim_time_recording(
    tmp_path: Path, storage: str, cmd_type: str, store: Stores
) -> None:
    bag = _nav2_bag(
        tmp_path / "nav2",
        storage=storage,
        store=get_typestore(store),
        cmd_type=cmd_type,
    )
    record = bags.evaluate_bag(bag, limits=LIMITS, accel_max=0.5)
    # on the sim clock: the odometry stamps, from the first one
    np.testing.assert_array_equal(record.t, (ODOM_TIMES - ODOM_TIMES[0]) / 1e9)
    # the commands recovered although a Twist is only on the wall clock
    # (1.8e9 s away, running 1/0.9 as fast): each is mapped to within 1-3 ms
    # of its send time, 10 ms from the nearest odometry stamp, so the held
    # command at every stamp is the one sent; the energy is the same sum in
    # another order (a few ulp of 4.4)
    expected = _energy_from_raw_messages()
    assert expected > 1.0  # |v| ~ 0.2 m/s for 20 s: not the 0.0 of a lost clock
    assert float(tsfmpc.control_energy(record)) == pytest.approx(
        expected, rel=0, abs=1e-9
    )
    # the plan in `map`, the odometry in `odom` through map -> odom: the error
    # is the one computed in `map` alone, from the robot's true pose there
    reference = tsfmpc.feasible_path(WAYPOINTS, LIMITS, accel_max=0.5)
    direct = tsfmpc.tracking_error(_truth_in_map(), reference(record.t).q)
    # two SE(2) products of poses of 10 m: a few ulp of 10 m (1e-14)
    np.testing.assert_allclose(record.e, direct, rtol=0, atol=1e-9)
    assert (record.metadata["frame_id"], record.metadata["clock"]) == ("map", "header")
    # and the localizer's own pose in `map` (/amcl_pose; a PoseStamped in one
    # case) gives the same errors
    amcl = bags.evaluate_bag(
        bag, odom_topic="/amcl_pose", cmd_topic=None, limits=LIMITS, accel_max=0.5
    )
    np.testing.assert_allclose(amcl.e, record.e, rtol=0, atol=1e-9)


def test_a_plan_in_map_without_map_to_odom_is_refused_naming_both_frames(
    tmp_path: Path,
) -> None:
    bag = _nav2_bag(tmp_path / "nav2", map_odom=False)
    with pytest.raises(ValueError, match="does not connect them") as refused:
        bags.evaluate_bag(bag, limits=LIMITS, accel_max=0.5)
    message = str(refused.value)
    assert "the path is in frame 'map' and the poses on '/odom' in frame 'odom'" in (
        message
    )
    assert (
        "does not connect them (odom -> base_link, base_link -> base_scan (static))"
        in (message)
    )
    with pytest.raises(ValueError, match=r"frame 'map'.*frame 'odom'"):
        bags.track_bag(
            bag,
            tmp_path / "out",
            tsfmpc.TaylorMPC(h=0.2, period=0.02),
            limits=LIMITS,
            accel_max=0.5,
        )
    assert not (tmp_path / "out").exists()


def test_track_a_nav2_recording_writes_a_driver_s_odometry_and_tf(
    tmp_path: Path,
) -> None:
    bag = _nav2_bag(tmp_path / "nav2")
    controller = tsfmpc.TaylorMPC(h=0.2, period=0.02)
    result = bags.track_bag(
        bag, tmp_path / "out", controller, limits=LIMITS, accel_max=0.5, storage="mcap"
    )
    # it started where the robot was, in the plan's frame
    np.testing.assert_allclose(result.q[0], _truth_in_map()[0], rtol=0, atol=1e-12)
    run = bags.read_bag(tmp_path / "out")
    assert run.odometry.frame_id == "odom"
    assert run.transforms.describe() == "odom -> base_link, map -> odom"
    # the output is evaluated in `map` through its /tf: the simulation's errors
    record = bags.evaluate_bag(tmp_path / "out", limits=LIMITS, accel_max=0.5)
    np.testing.assert_allclose(record.e, result.e, rtol=0, atol=1e-9)


def test_commands_without_a_header_need_a_topic_with_both_clocks(
    tmp_path: Path,
) -> None:
    bag = bags.write_bag(
        tmp_path / "b",
        path=_path(),
        commands=bags.StampedCommands(T0 + np.arange(3), np.ones((3, 2))),
    )
    with pytest.raises(
        ValueError, match=r"no header: they are on the bag's receive"
    ) as e:
        bags.read_bag(bag, odom_topic=None)
    assert "choose `clock` 'receive'" in str(e.value)
    run = bags.read_bag(bag, odom_topic=None, clock="receive")
    np.testing.assert_array_equal(run.commands.stamps, T0 + np.arange(3))
    with pytest.raises(ValueError, match="`clock` must be 'header' or 'receive'"):
        bags.read_bag(bag, clock="wall")


def test_a_clock_map_follows_a_simulation_slower_than_real_time() -> None:
    sim = ODOM_TIMES
    clock = bags.ClockMap.estimate("/odom", _wall(sim), sim)
    # halfway between two messages, and held beyond the last
    np.testing.assert_array_equal(
        clock(_wall(COMMAND_TIMES[:200])), COMMAND_TIMES[:200]
    )
    late = _wall(sim[-1:]) + 10**9
    assert clock(late)[0] == sim[-1] + 10**9
    assert clock.median_offset_ns == pytest.approx(SIM0 - WALL0, abs=2e9)


@pytest.mark.parametrize(
    ("quaternion", "match"),
    [
        ((0.0, 0.0, float("nan"), 1.0), "message 3 on '/odom' must have a finite"),
        (
            (0.0, 0.0, 0.0, 0.0),
            "message 3 on '/odom' must have an orientation quaternion of non-zero",
        ),
    ],
)
def test_a_bad_quaternion_in_a_bag_is_refused(
    tmp_path: Path, quaternion: tuple[float, ...], match: str
) -> None:
    bag = _nav2_bag(tmp_path / "nav2", bad_quaternion=quaternion)
    with pytest.raises(ValueError, match=match):
        bags.read_bag(bag)


def test_non_finite_poses_are_never_written(tmp_path: Path) -> None:
    odom = _odometry()
    poses = odom.poses.copy()
    poses[5, 2] = np.nan
    with pytest.raises(ValueError, match=r"`odometry` must be finite, got .* at row 5"):
        bags.write_bag(tmp_path / "b", odometry=bags.StampedPoses(odom.stamps, poses))
    with pytest.raises(ValueError, match="`commands` must be finite"):
        bags.write_bag(
            tmp_path / "b",
            commands=bags.StampedCommands(np.array([T0]), np.array([[np.inf, 0.0]])),
        )
    with pytest.raises(ValueError, match=r"`path.stamps` must be in \[0, "):
        bags.write_bag(tmp_path / "b", path=_path(stamps=-np.ones(201, np.int64)))
    assert list(tmp_path.iterdir()) == []


def test_a_folder_with_only_an_mcap_names_the_missing_metadata(tmp_path: Path) -> None:
    bag = bags.write_bag(
        tmp_path / "run", path=_path(), odometry=_odometry(), storage="mcap"
    )
    (bag / "metadata.yaml").unlink()
    with pytest.raises(ValueError, match=r"holds run\.mcap but no metadata\.yaml") as e:
        bags.read_bag(bag)
    assert f"`ros2 bag reindex {bag}` writes it" in str(e.value)
    run = bags.read_bag(bag / "run.mcap", cmd_topic=None)  # the file itself reads
    np.testing.assert_array_equal(run.odometry.stamps, _odometry().stamps)


def test_a_missing_topic_lists_those_that_fit(tmp_path: Path) -> None:
    bag = _nav2_bag(tmp_path / "nav2", odom_topic="/odometry/filtered")
    with pytest.warns(UserWarning, match="no topic '/odom'") as caught:
        run = bags.read_bag(bag)
    assert run.odometry is None
    assert [str(w.message) for w in caught] == [
        f"bag {str(bag)!r} has no topic '/odom' (its pose topics: '/amcl_pose' "
        "(geometry_msgs/msg/PoseWithCovarianceStamped), '/odometry/filtered' "
        "(nav_msgs/msg/Odometry); all its topics: /amcl_pose, /cmd_vel, "
        "/odometry/filtered, /plan, /tf, /tf_static): no poses read (choose one "
        "with `odom_topic`)"
    ]
    # the commands are put on the header clock through /tf instead
    np.testing.assert_allclose(
        run.commands.stamps - COMMAND_TIMES, 0.0, atol=4e6
    )  # within 4 ms (the TF's latency, 2-4 ms, against the commands' 1 ms)
    with pytest.raises(ValueError, match="carries nav_msgs/msg/Path, expected"):
        bags.read_bag(bag, odom_topic="/odometry/filtered", cmd_topic="/plan")


def test_commands_on_another_clock_are_named(tmp_path: Path) -> None:
    # a controller without use_sim_time: its TwistStamped on the wall clock
    wall = bags.StampedCommands(T0 + 4 * 10**17 + np.arange(5) * 10**8, np.ones((5, 2)))
    bag = bags.write_bag(
        tmp_path / "b",
        path=_path(),
        odometry=_odometry(),
        commands=wall,
        cmd_type="TwistStamped",
    )
    with pytest.warns(UserWarning, match="none of the 5 commands was sent within"):
        bags.evaluate_bag(bag)
