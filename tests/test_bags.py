"""ROS 2 bags written and read by rosbags (the `ros` extra): no mocked messages."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer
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


def _write_raw(folder: Path, messages: list[tuple[str, str, object, int]]) -> Path:
    with Writer(folder, version=9) as writer:
        conns: dict[str, object] = {}
        for topic, msgtype, msg, stamp in messages:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=STORE)
            writer.write(conns[topic], stamp, STORE.serialize_cdr(msg, msgtype))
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
    assert captured.err.splitlines() == [
        f"tsfmpc: warning: bag {str(source)!r} has no topic '/cmd_vel' (it has no "
        "topic of type geometry_msgs/msg/Twist or geometry_msgs/msg/TwistStamped; "
        "all its topics: /odom, /plan, /tf): no commands read"
    ]
    assert {p.name for p in (tmp_path / "report").iterdir()} == {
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
        bags.write_bag({str(good)!r}, odometry=odom, overwrite=True)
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
