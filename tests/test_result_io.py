"""SimulationResult.save and .load: save refuses what load would refuse; files named."""

from __future__ import annotations

import dataclasses
import json
import pickle

import numpy as np
import pytest

import tsfmpc
from tsfmpc import SimulationResult


@pytest.fixture(scope="module")
def result() -> SimulationResult:
    return tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.1), tsfmpc.circle(), [1.0, 0.1, 1.6], t_final=0.3, dt=0.01
    )


def test_a_diverged_batch_round_trips_with_its_nan_rows(tmp_path) -> None:
    # robot 1 starts beyond the divergence bound: stopped, its rows NaN
    res = tsfmpc.simulate(
        tsfmpc.TaylorMPC(h=0.1),
        tsfmpc.circle(),
        [[1.0, 0.0, 1.6], [1.0, 0.8, 1.6]],
        t_final=0.5,
        dt=0.01,
        divergence_bound=0.5,
        ignore_errors=True,
    )
    assert list(res.success) == [True, False]
    assert np.isnan(res.q[-1, 1]).all()
    back = SimulationResult.load(res.save(tmp_path / "diverged"))
    np.testing.assert_array_equal(back.q, res.q)  # NaN where NaN
    assert list(back.success) == [True, False]


def test_save_refuses_what_load_would_refuse(tmp_path, result) -> None:
    # the red team's: 5 rows of u for 3 times saved, then load refused the file
    bad = dataclasses.replace(result, t=result.t[:3], u=np.zeros((5, 2)))
    with pytest.raises(ValueError, match="`q` must have shape"):
        bad.save(tmp_path / "bad")
    short = dataclasses.replace(result, u=result.u[:-2])
    with pytest.raises(ValueError, match="`u` must have shape"):
        short.save(tmp_path / "bad")
    nan = dataclasses.replace(result, q=np.full_like(result.q, np.nan))
    with pytest.raises(ValueError, match="marked a success but its `q`"):
        nan.save(tmp_path / "bad")
    single = dataclasses.replace(result, q=result.q.astype(np.float32))
    with pytest.raises(ValueError, match="float64"):
        single.save(tmp_path / "bad")
    opaque = dataclasses.replace(result, metadata={"controller": object()})
    with pytest.raises(ValueError, match="`metadata`"):
        opaque.save(tmp_path / "bad")
    assert not list(tmp_path.iterdir())  # nothing written


def _write(path, result, **override) -> None:
    """Write a file as save does, with arrays or info replaced."""
    arrays = {n: getattr(result, n) for n in SimulationResult._ARRAYS}
    info = {
        "format": SimulationResult.FORMAT,
        "success": True,
        "status": "SUCCESS",
        "message": "",
        "failures": [],
        "metadata": {},
    }
    arrays.update({k: v for k, v in override.items() if k in arrays})
    info.update({k: v for k, v in override.items() if k in info})
    np.savez(path, info=np.array(json.dumps(info)), **arrays)


def test_a_file_of_nan_poses_marked_success_is_refused(tmp_path, result) -> None:
    path = tmp_path / "nan.npz"
    _write(path, result, q=np.full_like(result.q, np.nan))
    with pytest.raises(ValueError, match="marked a success but its `q` holds NaN"):
        SimulationResult.load(path)
    _write(path, result, t=result.t[::-1].copy())
    with pytest.raises(ValueError, match="`t` must be strictly increasing"):
        SimulationResult.load(path)


def test_empty_truncated_and_foreign_files_get_a_message(tmp_path, result) -> None:
    good = result.save(tmp_path / "good")
    data = good.read_bytes()
    cases = {
        "empty.npz": b"",
        "truncated.npz": data[: len(data) // 2],
        "head.npz": data[:10],
        "text.npz": b"x,y\n1,2\n",
        "pickled.npz": pickle.dumps({"q": [1, 2, 3]}),
    }
    expected = {
        "empty.npz": "empty",
        "truncated.npz": "truncated or damaged",
        "head.npz": "truncated or damaged",
        "text.npz": "never does",
        "pickled.npz": "never does",
    }
    for name, content in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(ValueError, match=expected[name]) as info:
            SimulationResult.load(path)
        assert "allow_pickle" not in str(info.value)
        assert "is not a saved SimulationResult" in str(info.value)
    npy = tmp_path / "array.npy"
    np.save(npy, np.zeros(3))
    with pytest.raises(ValueError, match="single array"):
        SimulationResult.load(npy)
    objects = tmp_path / "objects.npz"
    np.savez(objects, info=np.array([{"a": 1}], dtype=object))
    with pytest.raises(ValueError, match="never does") as info:
        SimulationResult.load(objects)
    assert "allow_pickle" not in str(info.value)
    with pytest.raises(FileNotFoundError):
        SimulationResult.load(tmp_path / "missing.npz")
