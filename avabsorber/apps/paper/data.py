"""The paper's stated parameters, its xi grid and its claims C1-C13, as data.

Reina, G. and Delle Rose, G. (2016) "Active vibration absorber for automotive
suspensions: a theoretical study", Int. J. Heavy Vehicle Systems 23(1), 21-39.
Section 4 (Table 1, eq. 17, the weights of Section 4.1, Section 4.2's road) and
the claims C1-C13 restated in the project's ``EQUATIONS.md``.

Everything the reproduction compares with lives here, fixed before any
computation and looked up by claim key (:func:`claim`), never by position:

- each numeric claim's printed value and the tolerance within which a computed
  value counts as ``reproduced`` (half a unit of the last printed digit,
  widened for values the paper gives as "about");
- each qualitative claim's thresholds (:class:`Threshold`): the number its
  words ("much lower", "far above", ...) are read as, with the sentence of the
  paper it interprets;
- the scale of each of C2-C6 in the alternative reading's distance to the
  printed values (:attr:`Claim.fit_scale`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Mapping

import numpy as np

from avabsorber.citations import PAPER

__all__ = ["CITATION", "TABLE_1", "WEIGHTS_PASSIVE", "WEIGHTS_ACTIVE", "ABSORBER_MASS_RATIO",
           "ROAD", "XI_GRID", "Threshold", "Claim", "CLAIMS", "claim", "reference_parameters", "Option",
           "READING_OPTIONS", "option", "C9_BOUND"]

# The citation's one record is shared with the symbolic side (avabsorber.derive.paper).
CITATION = PAPER

# Table 1: the reference quarter car.
TABLE_1 = MappingProxyType({"ms": 454.5, "mn": 45.45, "k": 27625.0, "copt": 2801.0, "kp": 221000.0})
# Section 4.1: weights of eq. (12).
WEIGHTS_PASSIVE = MappingProxyType({"rho1": 5.0e4, "rho2": 5.0e3, "rho3": 0.0})
WEIGHTS_ACTIVE = MappingProxyType({"rho1": 5.0e4, "rho2": 5.0e3, "rho3": 1.0e-5})
# Section 4.1: md = ms / 20 for both absorbers.
ABSORBER_MASS_RATIO = 1 / 20
# Section 4.2: ISO class C, 25 m/s, a 250 m road segment.
ROAD = MappingProxyType({"road_class": "C", "V": 25.0, "length": 250.0})
# Figure 2's abscissa: xi from 0.05 to 1.5, here in steps of 0.005.
XI_GRID = np.linspace(0.05, 1.5, 291)
XI_GRID.flags.writeable = False


@dataclass(frozen=True)
class Threshold:
    """A number that a word of the paper is read as.

    ``value`` is compared with a computed ratio (or frequency); ``reading``
    says how ("'much lower' read as < 0.7"); ``quote`` is the paper's sentence.
    """

    value: float
    reading: str
    quote: str


@dataclass(frozen=True)
class Claim:
    """One numeric or qualitative claim of the paper.

    ``paper`` is a float, a dict of floats, or None for a qualitative claim;
    ``tolerance`` has the same shape.  ``thresholds`` maps a name to the
    :class:`Threshold` a qualitative claim is judged with; ``fit_scale`` is
    the claim's unit in the alternative reading's distance to the printed
    values (None when the claim takes no part in it).
    """

    key: str
    statement: str
    where: str
    unit: str
    paper: object
    tolerance: object = None
    quote: str = ""
    thresholds: Mapping = field(default_factory=dict)
    fit_scale: float | None = None

    def threshold(self, name: str) -> float:
        """The value of threshold ``name`` of this claim."""
        if name not in self.thresholds:
            raise KeyError(f"claim {self.key} has no threshold {name!r}; it has {sorted(self.thresholds)}")
        return self.thresholds[name].value


_FIG3 = ("It can be seen that the active vibration absorber outperforms both the conventional suspension "
         "and the passive absorber in terms of tyre deflection and sprung-mass acceleration, whereas its "
         "suspension deflection is somewhat worse than the conventional system.")
_FIG4_OPTIMA = ("The first is obtained with a damping lower than the optimum damping (xi_opt) defined earlier, "
                "whereas the second for a damping value that is higher.")
_FIG4_ENVELOPE = ("By comparing the two envelopes, it is apparent that the active absorber offers better "
                  "performance than the passive absorber.")
_FIG8_BODY = ("One can see that the sprung mass acceleration and tyre deflection is considerably reduced at the "
              "sprung mass resonant frequency for the standard active control.")
_FIG8_HOP = ("However, no improvement is obtained at the unsprung mass resonant frequency compared to the active "
             "vibration absorber.")
_FIG8_LOW = "Moreover, the suspension deflection is considerably increased at low frequencies."
_FIG9 = ("Although, the active suspension shows good performance, one limitation is its high power consumption "
         "with respect to active mass dampers as demonstrated in Figure 9.")
# The alternative reading's distance counts each of C2-C6 in units of its printed precision: xi_opt is read
# off Figure 2 to the nearest 0.05 ("has a minimum at xi_opt=0.3"), the J improvements are "about" a
# percentage, read to the nearest 5 points (+- 2.5).
_XI_PRECISION = "xi_opt read off Figure 2 to the nearest 0.05"
_PERCENT_PRECISION = "'about' a percentage read to the nearest 5 points"

_CLAIMS = (
    Claim("C1", "copt = 2801 Ns/m from the formula of Genta and Morello", "Table 1", "N*s/m", 2801.0, 0.5,
          quote="Note that the optimum value of damping in terms of acceleration, c = copt = sqrt(k ms / 2) "
                "sqrt((kp + 2k) / kp), is adopted as suggested in Genta and Morello (2009)."),
    Claim("C2", "J(xi) of the passive absorber has its minimum at xi_opt = 0.30", "Figure 2", "xi", 0.30, 0.005,
          quote="A plot of J vs. the damping ratio ... is shown in Figure 2 (solid grey line), and has a minimum "
                "at xi_opt=0.3", fit_scale=0.05),
    Claim("C3", "J(xi) of the active absorber has its minimum at xi_opt = 0.25", "Figure 2", "xi", 0.25, 0.005,
          quote="Finally, the damping value of the suspension featuring an active vibration absorber resulted in "
                "xi_opt=0.25, as shown in Figure 2 (solid black line).", fit_scale=0.05),
    Claim("C4", "J: active absorber about 20 % better than the conventional suspension", "Section 4.1",
          "percent", 20.0, 2.5, fit_scale=2.5,
          quote="the active system resulted in an improvement of about 20% with respect to the conventional "
                "system"),
    Claim("C5", "J: active absorber about 15 % better than the passive absorber", "Section 4.1",
          "percent", 15.0, 2.5, fit_scale=2.5,
          quote="and of about 15% with respect to the passive vibration absorber"),
    Claim("C6", "J: passive absorber about 7 % better than the conventional suspension", "Section 4.1",
          "percent", 7.0, 2.5, fit_scale=2.5,
          quote="Finally, the passive vibration absorber was found to improve the overall performance of about "
                "7% with respect to the conventional system."),
    Claim("C7", "frequency response: the active absorber beats both others in tyre deflection and "
          "sprung-mass acceleration; its suspension stroke is somewhat worse than conventional",
          "Figure 3", "", None, quote=_FIG3, thresholds=MappingProxyType({
              "outperforms": Threshold(1.0, "'outperforms' read as a peak gain ratio < 1", _FIG3),
              "somewhat_worse": Threshold(1.0, "'somewhat worse' read as a peak stroke ratio > 1", _FIG3),
          })),
    Claim("C8", "r.m.s. acceleration vs r.m.s. tyre deflection over xi: comfort optimum below xi_opt, "
          "handling optimum above; the active envelope is better than the passive", "Figure 4", "", None,
          quote=f"{_FIG4_OPTIMA} {_FIG4_ENVELOPE}", thresholds=MappingProxyType({
              "envelope_dominated_share": Threshold(
                  1.0, "'better performance' of the envelope read as every point of the passive Pareto front "
                       "weakly dominated by the active curve (share = 1)", _FIG4_ENVELOPE),
          })),
    Claim("C9", "time domain (class C, 25 m/s, 250 m): std of sprung-mass acceleration -21.1 %, of tyre "
          "deflection -14.5 % (active absorber vs conventional)", "Figure 5", "percent reduction",
          {"sprung_acceleration": 21.1, "tyre_deflection": 14.5},
          {"sprung_acceleration": 0.05, "tyre_deflection": 0.05},
          quote="The active suspension shows a significant improvement over the standard system, with a "
                "reduction in the standard deviation of the sprung mass acceleration and tyre deflection of "
                "21.1% and 14.5%, respectively."),
    Claim("C10", "absorber stroke x5 at most about 8 cm; power P = u (x6 - x2) peaks at about 24 W",
          "Figure 6", "m, W", {"absorber_stroke": 0.08, "power": 24.0},
          {"absorber_stroke": 0.01, "power": 3.0},
          quote="Results for this simulation are shown in Figure 6, showing a maximum relative displacement of "
                "8 cm and a power peak of 24 W, attesting to the feasibility of this approach."),
    Claim("C11", "standard active suspension: much lower acceleration and tyre deflection at the body "
          "resonance, no gain at wheel hop over the active absorber, larger stroke at low frequency",
          "Figures 7-8", "", None, quote=f"{_FIG8_BODY} {_FIG8_HOP} {_FIG8_LOW}",
          thresholds=MappingProxyType({
              "much_lower": Threshold(0.7, "'much lower' read as < 0.7", _FIG8_BODY),
              "no_gain": Threshold(0.9, "'no gain' read as > 0.9", _FIG8_HOP),
              "larger": Threshold(1.0, "'considerably increased' read as a stroke ratio > 1", _FIG8_LOW),
              "body_band_hz": Threshold(
                  3.0, "the body resonance: the conventional car's acceleration peak below 3 Hz", _FIG8_BODY),
              "hop_band_hz": Threshold(
                  5.0, "the wheel hop: the conventional car's tyre deflection peak above 5 Hz", _FIG8_HOP),
              "low_frequency_hz": Threshold(0.5, "'low frequencies' read as 0.5 Hz", _FIG8_LOW),
          })),
    Claim("C12", "the control force of the active suspension is far above the active absorber's",
          "Figure 9", "", None, quote=_FIG9, thresholds=MappingProxyType({
              "far_above": Threshold(2.0, "'far above' read as a peak force gain more than twice the active "
                                          "absorber's", _FIG9),
          })),
    Claim("C13", "the absorber adds about 5 % to the vehicle mass", "Section 5", "percent", 5.0, 0.5,
          quote="As a final remark, it should be noted that one limitation of the proposed system is that the "
                "total weight of the vehicle will be increased by about 5%."),
)
CLAIMS: Mapping[str, Claim] = MappingProxyType({c.key: c for c in _CLAIMS})


def claim(key: str) -> Claim:
    """The claim ``key`` ("C1" to "C13")."""
    if key not in CLAIMS:
        raise KeyError(f"claim must be one of {', '.join(CLAIMS)}; got {key!r}")
    return CLAIMS[key]


def reference_parameters() -> dict:
    """Table 1, md = ms/20 and eq. (17): the parameters every design shares.

    kd = k ms md / (ms + md)^2 and cd = md / (ms + md) sqrt(3/2 kd ms^2 / (ms + md))
    (Den Hartog, eq. 17); copt = sqrt(k ms / 2) sqrt((kp + 2 k) / kp) (Table 1).
    """
    from ...vehicle.designs.tuning import c_opt, den_hartog  # the data stays cheap to import

    t = TABLE_1
    ms, k, kp = t["ms"], t["k"], t["kp"]
    md = ABSORBER_MASS_RATIO * ms
    kd, cd = den_hartog(ms, md, k)
    return {"ms": ms, "mn": t["mn"], "md": md, "k": k, "kp": kp, "kd": float(kd), "cd": float(cd),
            "copt": float(c_opt(ms, k, kp))}


@dataclass(frozen=True)
class Option:
    """One way of reading one open point of the paper.

    ``justification`` is the sentence of the paper (quoted, with its section)
    or the convention of the cited literature behind the option;
    ``contradicts`` names the stated fact the option contradicts (empty when
    none); ``artefact`` the numerical setting its numbers hang on (empty when
    none).  Such a reading is computed and shown, and never the best reading.
    """

    key: str
    label: str
    justification: str
    contradicts: str = ""
    artefact: str = ""


_EQ12 = "eq. (12): J = int [zs''^2 + rho1 (zs - zn)^2 + rho2 (zn - h)^2 + rho3 u^2] dt"
_EQ14 = "eq. (14): Q has k^2/ms^2 + rho1 at (1, 1), the state x1 = zs - zn, and rho2 at (3, 3), x3 = zn - h"
_WEIGHTS_41 = ("Section 4.1: 'considering typical ride characteristics corresponding to the following weights in "
               "the performance index: rho1 = 5.0 x 10^4, rho2 = 5.0 x 10^3, rho3 = 1.0 x 10^-5'")
_DEN_HARTOG = ("Section 4.1, eq. (17): 'a classical design method, proposed by Den Hartog (1947) for broadband "
               "applications of inertial dampers and known as the equal-peak method, is used'")
_MASS_41 = "Section 4.1: 'The mass of the passive vibration absorber, md, is chosen as 1/20 of the sprung mass.'"
_COPT_41 = ("Section 4.1: 'the optimum value of damping in terms of acceleration, c = copt = ..., is adopted as "
            "suggested in Genta and Morello (2009)'")
_SIGMA_42 = "Section 4.2: 'Excitation variance is typically assumed as sigma_d = 2 pi Gr V'"

# The open points of the paper and the ways the systematic search reads each (the first option of each
# dimension is the stated reading).  Numbers of the weights are searched on a grid (see .search).
_OPTIONS = {
    "mapping": (
        Option("stated", "rho1 on the suspension stroke x1, rho2 on the tyre deflection x3", f"{_EQ12}; {_EQ14}"),
        Option("swapped", "rho1 on the tyre deflection x3, rho2 on the suspension stroke x1",
               "the printed weights read as those of a cost that lists the tyre deflection first; nothing in the "
               "paper supports it", contradicts=f"{_EQ12} and {_EQ14}"),
    ),
    "comparison": (
        Option("whole", "C4-C6 compare the whole J of eq. (12), the control term included",
               "Section 4.1: 'When comparing the three systems in terms of performance index J'"),
        Option("performance", "C4-C6 compare J without the control term rho3 u^2 (the suspension performance)",
               "Section 5: 'active vibration absorbers could be effective in improving suspension performance of "
               "about 7% and 20%'"),
    ),
    "conventional": (
        Option("copt", "the conventional car at c = copt (Table 1)", _COPT_41),
        Option("own_optimum", "the conventional car at its own least-J damping ratio",
               "Section 4.1: 'a reference suspension, which is modelled as a passive, optimally damped QC system'",
               contradicts=_COPT_41),
    ),
    "tuning": (
        Option("eq17", "Den Hartog's equal-peak tuning as printed, cd = md/(ms+md) sqrt(3/2 kd ms^2/(ms+md))",
               _DEN_HARTOG),
        Option("sqrt3_over_2", "cd with the radical read as sqrt(3)/2: cd = md/(ms+md) (sqrt(3)/2) "
               "sqrt(kd ms^2/(ms+md))", "the typeset eq. (17) '√3 / 2 kd ms^2 / (ms + md)' leaves the extent of "
               "the radical open"),
        Option("warburton", "Warburton's optimum for broadband (white-noise) excitation of the primary mass: "
               "kd = md (omega_s sqrt(1 + mu/2)/(1 + mu))^2, zeta_d = sqrt(mu (1 + 3 mu/4) / (4 (1 + mu) (1 + mu/2)))",
               "Warburton (1982), the classical optimum of an absorber for random excitation, which the paper's "
               "'broadband applications' (Section 4.1) call for", contradicts="eq. (17) as printed"),
    ),
    "absorber_mass": (
        Option("sprung", "md = ms/20", _MASS_41),
        Option("quarter_car", "md = (ms + mn)/20, 5 % of the quarter car's mass",
               "Section 5: 'the total weight of the vehicle will be increased by about 5%'", contradicts=_MASS_41),
    ),
    "active_suspension": (
        Option("absorber_weights", "LQR of eq. (12) with the active absorber's weights, c = copt",
               "Section 4.3: 'Butsuen (1989), who also developed the LQR formulation adopted in this study'"),
        Option("own_cost", "the classical quarter-car LQR of eq. (12) with its control weight rho3 -> 0 (Hrovat "
               "1997)", "Section 4.3: 'Using similar system parameters'; the LQR of the cited literature "
               "weighs the control only through the acceleration"),
        Option("skyhook", "Karnopp's skyhook, u = -c_sky zs', c_sky of least J (eq. 12), c = copt",
               "Section 4.3: 'a standard active suspension configuration is considered, where an actuator is "
               "placed in parallel with the passive elements' (the standard law of such an actuator)"),
    ),
    "time_domain": (
        Option("stationary", "C9 the stationary std (exact covariance); C10 the median over seeded 250 m records "
               "at 1 ms of their maxima", "Section 4.2: 'modelled as a purely random variable (i.e., white-noise)'"),
        Option("records", "C9 and C10 the medians over seeded 250 m records at 1 ms (std and maxima of each)",
               "Section 4.2: 'Representative results for a 250 m-long road segment are shown in Figure 5'"),
        Option("per_metre", "the same medians over records whose road velocity is one sample per metre, held "
               "(dt = 1/V = 40 ms; a numerical artefact of a coarse road file)",
               "a road profile stored at 1 m spacing, as road data commonly are",
               artefact="the road's sample spacing (the report shows C9 and C10 against it)"),
    ),
    "intensity": (
        Option("2piGrV", "W = 2 pi Gr V, the two-sided intensity of the road velocity", _SIGMA_42),
        Option("GrV", "W = Gr V", "the one-sided spatial density Gr times V without the 2 pi of the paper",
               contradicts=_SIGMA_42),
        Option("iso", "W = 2 pi^2 n0^2 Gd(n0) V of ISO 8608 class C",
               "Section 4.2: 'The International Standard Organization (ISO) defines a road classification scheme "
               "based on the value of Gr (International Organization for Standardization, 1995)'"),
        Option("sample_variance", "sigma_d = 2 pi Gr V as the variance of each road sample: W = sigma_d dt",
               f"{_SIGMA_42}: a variance, as of the samples of a simulated white noise"),
    ),
}
READING_OPTIONS: Mapping[str, tuple] = MappingProxyType(_OPTIONS)


def option(dimension: str, key: str) -> Option:
    """The option ``key`` of the reading dimension ``dimension``."""
    if dimension not in READING_OPTIONS:
        raise KeyError(f"dimension must be one of {', '.join(READING_OPTIONS)}; got {dimension!r}")
    for o in READING_OPTIONS[dimension]:
        if o.key == key:
            return o
    raise KeyError(f"{dimension} must be one of {', '.join(o.key for o in READING_OPTIONS[dimension])}; "
                   f"got {key!r}")


# The bound of C9: the largest stationary tyre-deflection reduction an active absorber (md = ms/20, any kd, cd,
# c, any weights of eq. 12) reaches while it cuts the sprung-mass acceleration by the printed 21.1 %, over
# these bounds (wide enough that the optimum's active bounds are the limits kd, cd, rho1, rho3 -> 0).
C9_BOUND = MappingProxyType({
    "acceleration_reduction": 21.1,
    "bounds": MappingProxyType({"kd": (1.0, 1.0e6), "cd": (0.0, 1.0e5), "c": (0.0, 3.0e4), "rho1": (1.0e-4, 1.0e9),
                                "rho2": (1.0e-2, 1.0e11), "rho3": (1.0e-14, 1.0e2)}),
})
