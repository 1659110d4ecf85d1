"""Tuning rules: C1 (copt of Table 1), Den Hartog's closed forms, damping ratio."""

import numpy as np
import pytest

import avabsorber as av
from helpers import TABLE_1


def test_c_opt_is_genta_and_morellos_formula():
    """c_opt against the formula written out here, on Table 1's k, ms, kp."""
    ms, k, kp = TABLE_1["ms"], TABLE_1["k"], TABLE_1["kp"]
    value = float(av.c_opt(ms, k, kp))
    assert value == pytest.approx((k * ms / 2) ** 0.5 * ((kp + 2 * k) / kp) ** 0.5, rel=1e-15)
    # the formula does not depend on the unsprung mass, and scales as sqrt(k ms)
    assert float(av.c_opt(4 * ms, k, kp)) == pytest.approx(2 * value, rel=1e-15)


def test_den_hartog_tuning_closed_forms():
    """kd tunes the absorber to w_s/(1 + mu); cd gives zeta_d = sqrt(3 mu / (8 (1 + mu)^3))."""
    ms, k = 454.5, 27625.0
    for mu in (0.01, 0.05, 0.2):
        md = mu * ms
        kd, cd = av.den_hartog(ms, md, k)
        assert np.sqrt(kd / md) == pytest.approx(np.sqrt(k / ms) / (1 + mu), rel=1e-14)
        assert cd / (2 * np.sqrt(kd * md)) == pytest.approx(np.sqrt(3 * mu / (8 * (1 + mu) ** 3)), rel=1e-14)


def test_damping_ratio_round_trip_and_absorber_mass():
    xi = np.linspace(0.05, 1.5, 7)
    c = av.damping_from_ratio(xi, 454.5, 27625.0)
    np.testing.assert_allclose(av.damping_ratio(c, 454.5, 27625.0), xi, rtol=1e-15)
    assert av.absorber_mass(454.5) == pytest.approx(22.725)


# --- the rules at any representable scale


@pytest.mark.parametrize("scale", [1e-150, 1e-20, 1.0, 1e20, 1e150])
def test_tuning_rules_hold_at_any_representable_scale(scale):
    """No (nan, nan) from den_hartog(1e300, 1e300, 1e300), no c_opt overflowing to inf with only a
    RuntimeWarning.  The rules are homogeneous: masses x s and stiffnesses x t give kd x t, damping x sqrt(s t)."""
    ms, md, k, kp, c = 454.5, 22.725, 27625.0, 221000.0, 2801.0
    kd, cd = av.den_hartog(ms, md, k)
    s, t = scale, 1.0 / np.sqrt(scale) if scale > 1 else scale
    kd_s, cd_s = av.den_hartog(s * ms, s * md, t * k)
    assert kd_s == pytest.approx(t * kd, rel=1e-13) and cd_s == pytest.approx(np.sqrt(s) * np.sqrt(t) * cd, rel=1e-13)
    assert av.c_opt(s * ms, t * k, t * kp) == pytest.approx(np.sqrt(s) * np.sqrt(t) * av.c_opt(ms, k, kp), rel=1e-13)
    xi = av.damping_ratio(np.sqrt(s) * np.sqrt(t) * c, s * ms, t * k)
    assert xi == pytest.approx(av.damping_ratio(c, ms, k), rel=1e-13)
    assert av.damping_from_ratio(xi, s * ms, t * k) == pytest.approx(np.sqrt(s) * np.sqrt(t) * c, rel=1e-13)
