"""The closed-form law, Eqs. (7)-(22): identities at machine precision."""

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from tsfmpc import (
    TaylorMPC,
    error_dynamics,
    figure_eight,
    tracking_error,
    tsmpc_input,
    tsmpc_outputs,
)


def random_states(rng, n):
    e = rng.uniform(-2, 2, size=(n, 3)) * [1, 1, np.pi / 2]
    return e, rng.uniform(-3, 3, n), rng.uniform(-2, 2, n)


@pytest.mark.parametrize("h", [0.05, 0.1, 0.5, 2.0])
def test_outputs_obey_closed_loop_identity(rng, h):
    """Eqs. (21)-(22): y' + y / h = 0 under the law, at 2000 random states.

    y' is computed from the error dynamics (Eq. 6) and the output definition
    (Eq. 7); s is piecewise constant so y1' = e_x' - s e_y'.
    """
    e, v_ref, w_ref = random_states(rng, 2000)
    u = tsmpc_input(e, v_ref, w_ref, h=h)
    de = error_dynamics(e, u, v_ref, w_ref)
    s = np.sign(w_ref)
    y = tsmpc_outputs(e, w_ref)
    dy = np.stack((de[:, 0] - s * de[:, 1], de[:, 2]), -1)
    residual = dy + y / h
    # each term is O(|u| |e|) ~ 10/h; cancellation leaves a few ulp of that
    scale = np.abs(dy) + np.abs(y / h) + 1.0
    assert np.max(np.abs(residual) / scale) < 1e-13


def test_law_is_the_stationary_point_of_the_cost(rng):
    """dJ/du = 0 at the computed u (Eq. 8 with the Taylor prediction, Eq. 12)."""
    h = 0.2
    e, v_ref, w_ref = random_states(rng, 200)
    u = tsmpc_input(e, v_ref, w_ref, h=h)

    def cost(u_try):
        de = error_dynamics(e, u_try, v_ref, w_ref)
        s = np.sign(w_ref)
        y = tsmpc_outputs(e, w_ref)
        y_pred = y + h * np.stack((de[:, 0] - s * de[:, 1], de[:, 2]), -1)
        return 0.5 * np.sum(y_pred**2, axis=-1)

    d = 1e-6
    for i in range(2):
        step = np.zeros(2)
        step[i] = d
        grad = (cost(u + step) - cost(u - step)) / (2 * d)
        # J is quadratic in u, so the central difference is exact up to
        # round-off eps * |J| / d with |J| ~ 0 at the optimum
        np.testing.assert_allclose(grad, 0.0, atol=1e-7)
    assert np.all(cost(u) < 1e-20)


def test_matches_paper_eq_18_19_as_printed(rng):
    """Eq. (18)-(19) as printed in the paper (they are correct; Eq. 17 is not)."""
    h = 0.3
    e, v_ref, w_ref = random_states(rng, 500)
    x1, x2, x3 = e.T
    s = np.sign(w_ref)
    u2 = w_ref + x3 / h
    u1 = (
        (x1 - x2 * s)
        + (x2 + x1 * s) * (x3 + h * w_ref)
        + h * v_ref * (np.cos(x3) - s * np.sin(x3))
    ) / h
    np.testing.assert_allclose(
        tsmpc_input(e, v_ref, w_ref, h=h),
        np.stack((u1, u2), -1),
        rtol=1e-13,
        atol=1e-13,
    )


def test_vectorized_equals_loop(rng):
    e, v_ref, w_ref = random_states(rng, 50)
    batch = tsmpc_input(e, v_ref, w_ref, h=0.1)
    loop = np.stack([tsmpc_input(*a, h=0.1) for a in zip(e, v_ref, w_ref, strict=True)])
    np.testing.assert_array_equal(batch, loop)


def test_controller_single_and_batch_paths_agree(rng):
    """The float fast path (one robot) and the array path agree to round-off."""
    ref = figure_eight()(1.3)
    ctrl = TaylorMPC(h=0.1)
    q = ref.q + rng.normal(size=(100, 3))
    batch = ctrl(0.0, q, ref)
    single = np.stack([ctrl(0.0, qi, ref) for qi in q])
    # math.cos vs np.cos may differ by 1 ulp; terms are O(1/h)
    np.testing.assert_allclose(single, batch, rtol=1e-14, atol=1e-13)
    e = tracking_error(q, ref.q)
    np.testing.assert_allclose(
        batch, tsmpc_input(e, ref.v, ref.omega, h=0.1), atol=1e-13
    )


@given(
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(-3, 3),
    st.floats(-5, 5),
    st.floats(-3, 3),
    st.integers(-5, 5),
)
def test_angle_wrap_invariance(x, y, th, v_ref, w_ref, k):
    ctrl = TaylorMPC(h=0.2)
    ref = figure_eight()(0.7)
    from tsfmpc import ReferenceSample

    sample = ReferenceSample(t=0.0, q=ref.q, v=v_ref, omega=w_ref)
    u1 = ctrl(0.0, np.array([x, y, th]), sample)
    u2 = ctrl(0.0, np.array([x, y, th + 2 * np.pi * k]), sample)
    # wrapping th + 2 pi k costs ~|k| * 2 pi * eps in e_theta, amplified by 1/h
    np.testing.assert_allclose(u2, u1, rtol=1e-9, atol=1e-9)


def test_rigid_motion_invariance(rng):
    ref = figure_eight()(np.linspace(0, 6, 50))
    q = ref.q + rng.normal(size=(50, 3)) * 0.5
    ctrl = TaylorMPC(h=0.1)
    u = ctrl(0.0, q, ref)
    a, (dx, dy) = 1.1, (4.0, -7.0)
    c, s = np.cos(a), np.sin(a)

    def move(p):
        return np.stack(
            (
                c * p[:, 0] - s * p[:, 1] + dx,
                s * p[:, 0] + c * p[:, 1] + dy,
                p[:, 2] + a,
            ),
            -1,
        )

    from tsfmpc import ReferenceSample

    moved = ReferenceSample(t=ref.t, q=move(ref.q), v=ref.v, omega=ref.omega)
    np.testing.assert_allclose(ctrl(0.0, move(q), moved), u, rtol=1e-10, atol=1e-10)


def test_mirror_symmetry(rng):
    """(e_y, e_theta, omega_ref) -> -(...) maps (v, omega) -> (v, -omega)."""
    e, v_ref, w_ref = random_states(rng, 300)
    u = tsmpc_input(e, v_ref, w_ref, h=0.1)
    mirrored = tsmpc_input(e * [1, -1, -1], v_ref, -w_ref, h=0.1)
    np.testing.assert_allclose(mirrored, u * [1, -1], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize(
    ("v_ref", "w_ref", "h"),
    list(itertools.product([-1, 0, 2.5], [-1, 0, 0.3], [0.01, 1])),
)
def test_zero_error_gives_feedforward(v_ref, w_ref, h):
    np.testing.assert_array_equal(
        tsmpc_input([0, 0, 0], v_ref, w_ref, h=h), [v_ref, w_ref]
    )


def test_sign_switch_jump_is_two_ey_over_h():
    """RELIABILITY C3: a full flip of sgn(omega_ref) moves v by -2 e_y / h."""
    ey, h = 0.1, 0.2
    plus = tsmpc_input([0, ey, 0], 0.5, 1e-9, h=h)[0]
    minus = tsmpc_input([0, ey, 0], 0.5, -1e-9, h=h)[0]
    zero = tsmpc_input([0, ey, 0], 0.5, 0.0, h=h)[0]
    assert plus - minus == pytest.approx(-2 * ey / h, rel=1e-6)
    assert zero == pytest.approx(0.5 * (plus + minus), rel=1e-6)


def test_deadband_and_sign_at_zero(rng):
    noise = rng.choice([-1.0, 1.0], 200) * 1e-15
    e = np.array([0.0, 0.3, 0.0])
    chatter = tsmpc_input(e, 0.5, noise, h=0.1)[:, 0]
    calm = tsmpc_input(e, 0.5, noise, h=0.1, omega_deadband=1e-9)[:, 0]
    assert np.ptp(chatter) > 1.0  # +-3 m/s jumps without the deadband
    assert np.ptp(calm) < 1e-9
    # with s = 0 the lateral error is ignored: v = v_ref; with sign_at_zero = 1,
    # y1 = e_x - e_y and v = -e_y / h + v_ref
    np.testing.assert_allclose(tsmpc_input(e, 0.5, 0.0, h=0.1), [0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(
        tsmpc_input(e, 0.5, 0.0, h=0.1, sign_at_zero=1.0),
        [-0.3 / 0.1 + 0.5, 0.0],
        atol=1e-14,
    )


def test_smooth_sign_removes_the_jump_and_matches_sgn_away_from_zero():
    """sign_smoothing = eps: s = tanh(omega_ref / eps), continuous in omega_ref."""
    ey, h, eps = 0.1, 0.2, 0.05
    e = [0.0, ey, 0.0]
    w = np.linspace(-1e-6, 1e-6, 101)
    v = tsmpc_input(np.tile(e, (101, 1)), 0.5, w, h=h, sign_smoothing=eps)[:, 0]
    # dv/dw = -(ey / h) / eps + ey at 0 (the second from (e_y + s e_x) omega):
    # a 2e-6 sweep moves v by 2e-5, where sgn jumps by 2 ey / h = 1.0
    assert np.ptp(v) == pytest.approx(2e-6 * (ey / (h * eps) - ey), rel=1e-6)
    far = tsmpc_input(e, 0.5, 0.5, h=h, sign_smoothing=1e-3)
    np.testing.assert_allclose(far, tsmpc_input(e, 0.5, 0.5, h=h), atol=1e-12)
    ctrl = TaylorMPC(h=h, sign_smoothing=eps)
    ref = figure_eight()(0.0)  # omega_ref = 0 exactly at the start
    np.testing.assert_allclose(
        ctrl(0.0, ref.q, ref), tsmpc_input([0, 0, 0], ref.v, ref.omega, h=h)
    )
    with pytest.raises(ValueError, match="sign_smoothing"):
        TaylorMPC(h=h, sign_smoothing=-1.0)


def test_controller_is_stateless_and_recovers_after_error():
    ctrl = TaylorMPC(h=0.1)
    ref = figure_eight()(0.5)
    q = ref.q + [0.1, -0.2, 0.3]
    before = ctrl(0.0, q, ref)
    with pytest.raises(ValueError, match="finite"):
        ctrl(0.0, [np.nan, 0.0, 0.0], ref)
    np.testing.assert_array_equal(ctrl(0.0, q, ref), before)
    np.testing.assert_array_equal(TaylorMPC(h=0.1)(0.0, q, ref), before)


def test_inputs_are_not_mutated():
    q = np.array([0.1, 0.2, 0.3])
    q.setflags(write=False)
    ref = figure_eight()(0.5)
    TaylorMPC(h=0.1)(0.0, q, ref)
    np.testing.assert_array_equal(q, [0.1, 0.2, 0.3])
