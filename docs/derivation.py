"""Symbolic check of the law, its errata and the closed-loop identities.

Run: ``python docs/derivation.py`` (needs sympy, a dev dependency). Every
formula of ``docs/theory.md`` that is not checked numerically by the test
suite is checked here; the script exits non-zero on any mismatch, and a test
runs it when sympy is installed.
"""

from __future__ import annotations

import sympy as sp

x1, x2, x3, u1, u2, vr, wr, h = sp.symbols("x1 x2 x3 u1 u2 v_r omega_r h", real=True)
s = sp.Symbol("s", real=True)  # sgn(omega_r), piecewise constant

# Error dynamics, Eq. (6)
dx1 = vr * sp.cos(x3) - u1 + x2 * u2
dx2 = vr * sp.sin(x3) - x1 * u2
dx3 = wr - u2

# Outputs, Eq. (7), and their derivatives (s constant between switches)
y1, y2 = x1 - x2 * s, x3
dy1, dy2 = sp.expand(dx1 - s * dx2), dx3

checks: list[tuple[str, sp.Expr]] = []

# Eq. (20), the correct form of Eq. (13)
eq20 = -u1 + u2 * (x2 + x1 * s) + vr * (sp.cos(x3) - s * sp.sin(x3))
checks.append(("y1' equals Eq. (20)", dy1 - eq20))

# Cost, Eq. (8), with the first-order Taylor prediction, Eq. (12)
J = sp.Rational(1, 2) * ((y1 + h * dy1) ** 2 + (y2 + h * dy2) ** 2)
sol = sp.solve([sp.diff(J, u1), sp.diff(J, u2)], [u1, u2], dict=True)
if len(sol) != 1:
    raise SystemExit(f"expected one stationary point, got {sol}")
u1_star, u2_star = sol[0][u1], sol[0][u2]

# Eqs. (18)-(19) as printed
u2_paper = wr + x3 / h
u1_paper = (
    (x1 - x2 * s)
    + (x2 + x1 * s) * (x3 + h * wr)
    + h * vr * (sp.cos(x3) - s * sp.sin(x3))
) / h
checks.append(("omega* equals Eq. (19)", u2_star - u2_paper))
checks.append(("v* equals Eq. (18)", u1_star - u1_paper))

# The Hessian is positive definite: the stationary point is the minimum
H = sp.hessian(J, (u1, u2))
checks.append(("det Hessian = h^4 > 0", sp.det(H) - h**4))

# Eq. (17): the linear system A u = B behind (18). The correct coefficients
# carry (x2 + x1 s); the paper prints (x1 + x2 s).
grad = sp.Matrix([sp.diff(J, u1), sp.diff(J, u2)])
A = grad.jacobian([u1, u2])
checks.append(("A12 = -h^2 (x2 + x1 s)", A[0, 1] + h**2 * (x2 + x1 * s)))
checks.append(("A21 = -h^2 (x2 + x1 s)", A[1, 0] + h**2 * (x2 + x1 * s)))
checks.append(
    ("A22 = h^2 (1 + (x2 + x1 s)^2)", A[1, 1] - h**2 * (1 + (x2 + x1 * s) ** 2))
)
wrong = A[0, 1] + h**2 * (x1 + x2 * s)
if sp.simplify(wrong) == 0:
    raise SystemExit("the printed (x1 + x2 s) would be correct: erratum not confirmed")

# Closed loop, Eqs. (21)-(22): y' + y/h = 0
at_law = {u1: u1_paper, u2: u2_paper}
checks.append(("y1' + y1/h = 0", dy1.subs(at_law) + y1 / h))
checks.append(("y2' + y2/h = 0", dy2.subs(at_law) + y2 / h))

# Output-space compensation: omega += phi2, v += phi1 + (x2 + x1 s) phi2
p1, p2 = sp.symbols("phi1 phi2", real=True)
at_comp = {u1: u1_paper + p1 + (x2 + x1 * s) * p2, u2: u2_paper + p2}
checks.append(("y1' = -y1/h - phi1", dy1.subs(at_comp) + y1 / h + p1))
checks.append(("y2' = -y2/h - phi2", dy2.subs(at_comp) + y2 / h + p2))

# Converged outputs (y1 = y2 = 0, s = sgn(omega_r) = +-1): Eqs. (24)-(25)
# x1 = s x2 and x3 = 0 give x2' = -|omega_r| x2
conv = {x1: s * x2, x3: 0}
dx2_conv = dx2.subs(at_law).subs(conv)
checks.append(
    (
        "x2' = -s omega_r x2 (= -|omega_r| x2)",
        sp.expand(dx2_conv + s * wr * x2).subs(s**2, 1),
    )
)

# Look-ahead output (tsfmpc.controllers.lookahead): P = p + b (cos th, sin th) and its
# reference; y = P_r - P in the world frame with the law
# (v, b w) = R(th)^T (P_r' + y / h) gives y' + y/h = 0 for any b != 0.
px, py, th, thr, vr_, b = sp.symbols("p_x p_y theta theta_r v_r b", real=True)
xr_, yr_ = sp.symbols("x_r y_r", real=True)
c_, s_ = sp.cos(th), sp.sin(th)
ya = sp.Matrix(
    [xr_ + b * sp.cos(thr) - px - b * c_, yr_ + b * sp.sin(thr) - py - b * s_]
)
dPr = sp.Matrix(
    [vr_ * sp.cos(thr) - b * wr * sp.sin(thr), vr_ * sp.sin(thr) + b * wr * sp.cos(thr)]
)
target = dPr + ya / h
v_la = c_ * target[0] + s_ * target[1]
w_la = (c_ * target[1] - s_ * target[0]) / b
dP = sp.Matrix([v_la * c_ - b * w_la * s_, v_la * s_ + b * w_la * c_])
for i, name in enumerate(("x", "y")):
    checks.append(
        (f"look-ahead: y_{name}' + y_{name}/h = 0", (dPr - dP)[i] + ya[i] / h)
    )

# Held look-ahead law on a straight line (tsfmpc.controllers.lookahead): the
# one-sample map of the exact unicycle under the input held over Ts, linearized
# at zero error, with a = Ts/h and c = Ts v_r/b. The characteristic polynomials
# and their Jury bounds are those the module states (c < 2 - a at the sample's
# start, c < (4 - 2a)/(2 + a) at mid-sample; the compensated outputs are checked
# numerically, tests/test_every_path.py).
Ts, aa, cc = sp.symbols("T_s a c", positive=True)
lam = sp.Symbol("lambda")
qx, qy, qth = sp.symbols("q_x q_y q_theta", real=True)


def _held_arc(x0, y0, t0, v, w, tau):
    # the exact arc at constant (v, w); sinc to second order (first
    # derivatives at w = 0 need no more)
    sinc = 1 - (w * tau / 2) ** 2 / 6
    return (
        x0 + v * tau * sinc * sp.cos(t0 + w * tau / 2),
        y0 + v * tau * sinc * sp.sin(t0 + w * tau / 2),
        t0 + w * tau,
    )


def _look_ahead_law(x0, y0, t0, x_ref):
    # the law on a reference along x at (x_ref, 0, 0), v_r, omega_r = 0
    ex_ = x_ref + b - (x0 + b * sp.cos(t0))
    ey_ = -(y0 + b * sp.sin(t0))
    dx_, dy_ = vr_ + ex_ / h, ey_ / h
    c0, s0 = sp.cos(t0), sp.sin(t0)
    return c0 * dx_ + s0 * dy_, (c0 * dy_ - s0 * dx_) / b


for mid, poly, bound in (
    (
        False,
        lam**2 + (aa + cc + aa * cc / 2 - 2) * lam + 1 - aa - cc + aa * cc / 2,
        2 - aa,
    ),
    (
        True,
        lam**2 + (aa + cc + aa * cc - 2) * lam + 1 - aa - cc,
        (4 - 2 * aa) / (2 + aa),
    ),
):
    if mid:
        xm, ym, tm = _held_arc(qx, qy, qth, vr_, 0, Ts / 2)
        v_h, w_h = _look_ahead_law(xm, ym, tm, vr_ * Ts / 2)
    else:
        v_h, w_h = _look_ahead_law(qx, qy, qth, 0)
    x1_, y1_, t1_ = _held_arc(qx, qy, qth, v_h, w_h, Ts)
    step = sp.Matrix([x1_ - vr_ * Ts, y1_, t1_])
    jac = step.jacobian([qx, qy, qth]).subs({qx: 0, qy: 0, qth: 0})
    jac = jac.subs({h: Ts / aa}).subs({b: Ts * vr_ / cc})
    label = "mid-sample" if mid else "sample start"
    charpoly = sp.expand(jac.charpoly(lam).as_expr())
    checks.append(
        (
            f"held look-ahead ({label}): char. polynomial",
            charpoly - sp.expand((lam - 1 + aa) * poly),
        )
    )
    # Jury: lambda^2 + p lambda + q is Schur iff |q| < 1, 1 + p + q > 0 and
    # 1 - p + q > 0; at c = the bound, one of them is exactly 0 (a = 1/2)
    p_, q_ = poly.coeff(lam, 1), poly.coeff(lam, 0)
    at_bound = {cc: bound.subs(aa, sp.Rational(1, 2)), aa: sp.Rational(1, 2)}
    edges = [(1 + p_ + q_), (1 - p_ + q_), (1 - q_), (1 + q_)]
    checks.append(
        (
            f"held look-ahead ({label}): Jury bound is tight",
            sp.Mul(*(sp.simplify(e.subs(at_bound)) for e in edges)),
        )
    )

failed = 0
for name, expr in checks:
    ok = sp.simplify(sp.expand(expr)) == 0
    failed += not ok
    print(f"{'ok  ' if ok else 'FAIL'} {name}")
if failed:
    raise SystemExit(f"{failed} identities failed")
print(f"all {len(checks)} identities hold")
