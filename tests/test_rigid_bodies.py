"""Rigid bodies: the kinematics derived from rotations, and the generated state space against the
generalised equations M q'' + C q' + K q + Ch h' + Kh h = Bu u (checked against the second
derivation route in test_derivation) in the frequency domain, through the coordinate map."""

import numpy as np
import pytest
import sympy as sp

from avabsorber.derive.kinematics import point_height
from avabsorber.vehicle.cars import ABSORBERS, FULL_CAR, HALF_CAR
from derive_cache import derived

OMEGA = 2 * np.pi * np.array([0.2, 1.3, 7.0])


def test_point_height_is_the_linearised_exact_height():
    """The linearisation agrees with the exact height of the rotated point to second order."""
    z, theta, phi, x, y = sp.symbols("z theta phi x y")
    linear = point_height({"heave": z, "pitch": theta, "roll": phi}, x, y)
    assert sp.expand(linear - (z - x * theta + y * phi)) == 0
    # Exact: pitch about y then roll about x, evaluated at small angles by numbers.
    rng = np.random.default_rng(2)
    for _ in range(3):
        t, p, xv, yv = rng.normal(size=4) * [1e-4, 1e-4, 1.5, 0.8]
        exact = -np.sin(t) * xv + np.cos(t) * np.sin(p) * yv
        assert abs(float(linear.subs({z: 0, theta: t, phi: p, x: xv, y: yv})) - exact) < 1e-7 * max(abs(xv), 1)


def _numeric(model, values):
    subs = {s: values[str(s)] for s in model.parameters}
    g = {k: np.array(v.subs(subs), dtype=float).reshape(v.shape) for k, v in model.generalised.items()}
    return g


@pytest.mark.parametrize("name, base", [("half_car", HALF_CAR), ("half_car_absorbers", {**HALF_CAR, **ABSORBERS}),
                                        ("full_car", FULL_CAR)])
def test_state_space_through_coordinates_is_the_generalised_equations(name, base):
    """q(jw) from the generated (A, B1, B2, T, E) equals -(M s^2 + C s + K)^-1 (Ch s + Kh) h and
    (M s^2 + C s + K)^-1 Bu u: the state convention, the structured elimination and the shaped roads."""
    import importlib

    module = importlib.import_module(f"avabsorber.generated.{name}")
    model = derived(name)
    values = {p: base[p] for p in module.PARAMETERS}
    A, B1, B2 = module.state_space(**values)
    T, E = module.coordinates(**values)
    g = _numeric(model, values)
    n, shaped = A.shape[0], bool(module.ROAD_CUTOFF)
    for w in OMEGA:
        s = 1j * w
        X = np.linalg.solve(s * np.eye(n) - A, np.hstack([B1, B2]))
        h_per_d = 1 / (s + values["w0"]) if shaped else 1 / s
        q_d = T @ X[:, :B1.shape[1]] + E * h_per_d
        q_u = T @ X[:, B1.shape[1]:]
        Z = g["M"] * s**2 + g["C"] * s + g["K"]
        expected_d = -np.linalg.solve(Z, g["Ch"] * s + g["Kh"]) * h_per_d
        expected_u = np.linalg.solve(Z, g["Bu"])
        np.testing.assert_allclose(q_d, expected_d, rtol=1e-9, atol=1e-12 * np.abs(expected_d).max())
        if B2.shape[1]:
            np.testing.assert_allclose(q_u, expected_u, rtol=1e-9, atol=1e-12 * np.abs(expected_u).max())


def _two_road_body(dofs, hangs_from, elements, outputs, cutoff="", y=False):
    """One rigid body (points f at +a, r at -b, along x or, with ``y``, across) on two roads."""
    from avabsorber.derive.layout import Layout, Point, RigidBody, Road

    arm = "y" if y else "x"
    body = RigidBody("s", mass="m" if "heave" in dofs else "", hangs_from=hangs_from, dofs=dofs,
                     pitch_inertia="I" if "pitch" in dofs else "", roll_inertia="I" if "roll" in dofs else "",
                     points=(Point("f", **{arm: "a"}), Point("r", **{arm: "-b"})))
    positions = ("", "") if y else ("a", "-b")
    roads = (Road("rf", "hf", "df", position=positions[0]), Road("rr", "hr", "dr", position=positions[1]))
    return Layout(name="two_legs", bodies=(body,), roads=roads, elements=elements, outputs=outputs,
                  road_cutoff=cutoff)


def _bounce_pitch(outputs):
    from avabsorber.derive.layout import Damper, Spring

    legs = (Spring("kf", "s.f", "rf", "k1"), Spring("kr", "s.r", "rr", "k2"),
            Damper("cf", "s.f", "rf", "c1"), Damper("cr", "s.r", "rr", "c2"))
    return _two_road_body(("heave", "pitch"), ("kf", "kr"), legs, outputs)


def test_bounce_pitch_body_on_two_spring_damper_legs_is_the_textbook_model():
    """The classic bounce-pitch model: M, K, C, Ch, Kh as written by hand for q = (z, theta), a point at x
    rising by z - x*theta; and the state space (leg deflections, z', theta') derived by hand from them."""
    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layout import Deflection, RelativeVelocity

    model = derive_model(_bounce_pitch((Deflection("front", "s.f", "rf"), RelativeVelocity("rate", "s.r", "s"))))
    m, I, a, b, k1, k2, c1, c2 = sp.symbols("m I a b k1 k2 c1 c2", positive=True)
    g = model.generalised
    hand = {
        "M": sp.diag(m, I),
        "K": sp.Matrix([[k1 + k2, -a * k1 + b * k2], [-a * k1 + b * k2, a**2 * k1 + b**2 * k2]]),
        "C": sp.Matrix([[c1 + c2, -a * c1 + b * c2], [-a * c1 + b * c2, a**2 * c1 + b**2 * c2]]),
        "Kh": sp.Matrix([[-k1, -k2], [a * k1, -b * k2]]),
        "Ch": sp.Matrix([[-c1, -c2], [a * c1, -b * c2]]),
    }
    for key, matrix in hand.items():
        assert sp.simplify(g[key] - matrix) == sp.zeros(2, 2), key
    # x = (df, dr, z', theta') with df = z - a theta - hf, dr = z + b theta - hr; road velocities d = h'.
    vf = lambda zd, td: zd - a * td  # noqa: E731  (front point's velocity)
    vr = lambda zd, td: zd + b * td  # noqa: E731
    x1, x2, x3, x4, d1, d2 = sp.symbols("x1:5 d1 d2")
    front, rear = vf(x3, x4) - d1, vr(x3, x4) - d2  # leg deflection rates
    rates = [front, rear, (-k1 * x1 - k2 * x2 - c1 * front - c2 * rear) / m,
             (a * k1 * x1 - b * k2 * x2 + a * c1 * front - b * c2 * rear) / I]
    state, dist = [x1, x2, x3, x4], [d1, d2]
    A_hand = sp.Matrix([[sp.diff(r, v) for v in state] for r in rates])
    B1_hand = sp.Matrix([[sp.diff(r, v) for v in dist] for r in rates])
    assert sp.simplify(model.A - A_hand) == sp.zeros(4, 4)
    assert sp.simplify(model.B1 - B1_hand) == sp.zeros(4, 2)
    assert sp.simplify(model.C - sp.Matrix([[1, 0, 0, 0], [0, 0, 0, b]])) == sp.zeros(2, 4)  # z(r)' - z' = b*theta' 
    # Numbers: A's eigenvalues are those of the second-order pencil det(M s^2 + C s + K) = 0.
    values = dict(m=600.0, I=900.0, a=1.1, b=1.4, k1=2.1e4, k2=2.5e4, c1=1.4e3, c2=1.7e3)
    num = model.evaluate(values, keys=("A",))["A"]
    sub = {sp.Symbol(k, positive=True): v for k, v in values.items()}
    Mn, Cn, Kn = (np.array(hand[k].subs(sub), dtype=float) for k in ("M", "C", "K"))
    companion = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(Mn, Kn), -np.linalg.solve(Mn, Cn)]])
    assert np.allclose(np.sort_complex(np.linalg.eigvals(num)), np.sort_complex(np.linalg.eigvals(companion)),
                       rtol=1e-10)


def test_bounce_pitch_acceleration_with_dampers_to_the_road_names_the_dampers():
    """Its body acceleration contains c*h'/m: white road velocity gives it infinite variance (refused)."""
    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layout import Acceleration, LayoutError

    with pytest.raises(LayoutError, match=r"output 'acc': it depends directly on the road velocity.*"
                       r"dampers \['cf', 'cr'\] connect straight to a road"):
        derive_model(_bounce_pitch((Acceleration("acc", "s"),)))


def test_bounce_pitch_on_springs_gives_the_acceleration_output():
    """Without dampers to the road the acceleration is well posed: z'' = -(k1 df + k2 dr)/m."""
    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layout import Acceleration, Spring

    legs = (Spring("kf", "s.f", "rf", "k1"), Spring("kr", "s.r", "rr", "k2"))
    model = derive_model(_two_road_body(("heave", "pitch"), ("kf", "kr"), legs, (Acceleration("acc", "s"),)))
    m, k1, k2 = sp.symbols("m k1 k2", positive=True)
    assert sp.simplify(model.C - sp.Matrix([[-k1 / m, -k2 / m, 0, 0]])) == sp.zeros(1, 4)


@pytest.mark.parametrize("dof", ["pitch", "roll"])
def test_one_rotation_on_two_roads_with_a_cutoff_is_derived(dof):
    """A pitch-only (roll-only) body hangs from its front (left) leg; the other road acts through its
    spring alone.  By hand: a point at arm r moves by -r*theta (pitch) or +r*phi (roll), so
    I angle'' = -(a^2 k1 + b^2 k2) angle + s*(a k1 hf - b k2 hr) with s = -1 (pitch) or +1 (roll), and
    the state x1 = s*a*angle - hf."""
    from avabsorber.derive.equations import derive_model
    from avabsorber.derive.layout import AngularAcceleration, LayoutError, Spring

    legs = (Spring("kf", "s.f", "rf", "k1"), Spring("kr", "s.r", "rr", "k2"))
    outputs = (AngularAcceleration("ang", "s", dof),)
    model = derive_model(_two_road_body((dof,), ("kf",), legs, outputs, cutoff="w0", y=dof == "roll"))
    I, a, b, k1, k2, w0 = sp.symbols("I a b k1 k2 w0", positive=True)
    sign = -1 if dof == "pitch" else 1
    x1, x2, hf, hr = sp.symbols("x1 x2 hf hr")
    angle = (x1 + hf) / (sign * a)
    acc = (-(a**2 * k1 + b**2 * k2) * angle + sign * (a * k1 * hf - b * k2 * hr)) / I
    rates = [sign * a * x2 + w0 * hf, acc, -w0 * hf, -w0 * hr]  # x1' = s a angle' - hf', hf' = -w0 hf + d
    state = [x1, x2, hf, hr]
    A_hand = sp.Matrix([[sp.diff(r, v) for v in state] for r in rates])
    assert sp.simplify(model.A - A_hand) == sp.zeros(4, 4)
    assert sp.simplify(model.C - A_hand[1:2, :]) == sp.zeros(1, 4)
    with pytest.raises(LayoutError, match=r"springs \['kr'\]: their deflections depend on road elevations"):
        derive_model(_two_road_body((dof,), ("kf",), legs, outputs, y=dof == "roll"))
