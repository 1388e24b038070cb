"""Rule-based semi-active control of cars whose corners carry the Spencer MR damper.

The corner's input is then the damper's voltage command ``v`` [V] (:mod:`ridecontrol.elements.mr_damper`),
not a force: the damper only ever follows the voltage through its own dynamics, so whatever a law
commands, the force stays the force of a passive (if controllable) device. Each law below is
evaluated once per step, at the grid state, and held over the step; it is evaluated per corner
from that corner's own signals:

* ``vb`` the body's absolute velocity above the corner, ``ab`` its acceleration;
* ``dd`` the deflection rate (body minus wheel, > 0 extending), ``vw = vb - dd`` the wheel's velocity;
* ``F`` the damper's force in tension (it resists extension: ``-F`` on the body, ``+F`` on the
  wheel), at the current state; ``F0``, ``F1`` the force at the same state with the filtered
  voltage at 0 and at ``v_max``.

=======================  =====================================================================
semi_soft                ``v = 0`` (the passive soft damper)
semi_hard                ``v = v_max``
semi_fixed               ``v = [controllers.semi_fixed] voltage``
semi_skyhook_on_off      ``v = v_max`` where ``vb dd > 0``, else 0
semi_skyhook             continuous (clipped) skyhook: the force ``F* = c_sky vb`` where
                         ``vb dd > 0``, realised through the damper's state, else 0 V
semi_groundhook          ``v = v_max`` where ``vw dd < 0`` (the wheel's damper to the ground), else 0
semi_sh_add              mixed skyhook / acceleration-driven damper (Savaresi and Spelta 2007)
semi_clipped_optimal     clipped-optimal (Dyke et al. 1996) on the LQR force
=======================  =====================================================================

Why the sign conditions. A damper force in tension ``F`` takes the power ``F dd`` from the car:
it can only produce a force of the sign of ``dd`` (up to its small stored energy). Skyhook wants
the tension ``c_sky vb`` (a body force ``-c_sky vb``): achievable when ``vb dd > 0``. Groundhook
wants the wheel force ``-c_gnd vw``, i.e. the tension ``-c_gnd vw``: achievable when ``vw dd < 0``.

**Continuous skyhook: the voltage from the desired force.** The force depends on the voltage only
through the filtered voltage ``u`` (``c0(u)``, ``c1(u)``, ``alpha(u)`` are affine in it, so ``F``
is a ratio of polynomials in ``u``, nearly affine: ``c1/(c0 + c1)`` changes by a few percent over
``[0, v_max]``). The law takes the secant of ``F(u)`` through ``F0 = F(0)`` and ``F1 = F(v_max)``
at the current ``(d, dd, y, z)`` and inverts it, ``v = v_max (F* - F0)/(F1 - F0)``, clipped to
``[0, v_max]`` (0 V when ``F1 = F0``, where voltage changes nothing). It is exact at both ends.
The command then reaches the damper through its filter (rate ``eta``).

**Skyhook-ADD** (S. M. Savaresi and C. Spelta, "Mixed sky-hook and ADD: approaching the filtering
limits of a semi-active suspension", J. Dyn. Sys., Meas., Control 129(4), 382-392, 2007,
doi:10.1115/1.2745846). The project's search tool found the paper's abstract (sky-hook is
quasi-optimal around the body resonance, ADD beyond it; a simple switching law mixes them) but not
its text; the law here is the one that paper states, as the literature reproduces it
(Koulocheris et al. 2017, IOP Conf. Ser. 252 012022, compare it as "Mixed Skyhook-ADD"):

    v = v_max  if  (ab**2 - alpha**2 vb**2 <= 0  and  vb dd > 0)      (skyhook's condition)
               or  (ab**2 - alpha**2 vb**2 >  0  and  ab dd > 0)      (ADD's condition)
    v = 0      otherwise

``alpha`` [rad/s] is the frequency where the two laws cross: the sign of ``ab**2 - alpha**2
vb**2`` tells whether the body's motion is mostly below it (skyhook) or above it (ADD). It is
``2 pi [controllers.semi_sh_add] crossover_frequency``; the paper tunes it to its car, the default
here is a tuning choice, not the paper's number.

**Clipped-optimal** (S. J. Dyke, B. F. Spencer Jr., M. K. Sain and J. D. Carlson, "Modeling and
control of magnetorheological dampers for seismic response reduction", Smart Mater. Struct. 5,
565-575, 1996): the desired force ``F*`` of a linear optimal design, and ``v = v_max H((F* - F) F)``
(``H`` the unit step): full voltage when the measured force must grow in magnitude towards ``F*``
and has its sign, else 0 V. ``F*`` here is the LQR force of the car's design model: the same car
with an ideal actuator in place of the MR damper (same other elements), linearised as the ``lqr``
controller does (:meth:`ridecontrol.models.Model.reduced_linearisation`); the actuator's ``u``
pushes the body up, so the tension is ``F* = -u = K q``.

The policies read the plant's true state; with ``[controllers] state = "estimated"`` the
estimator's wrapper calls :meth:`SemiActivePolicy.act` with the filter's estimate instead (not
tested here). They check at design that every corner has an ``mr_damper``, the corner's only input.
"""

from __future__ import annotations

import math
import numpy as np
from pydantic.dataclasses import dataclass

from ..params import STRICT, ConfigError, NonNegative, Positive
from .core import Controller, SampledPolicy, _diag, lqr_gain, register_controller, sampled_closed_loop

__all__ = ["SemiActivePolicy", "MRCorners", "SemiSoft", "SemiHard", "SemiFixed", "SemiFixedSettings",
           "SemiSkyhookOnOff", "SemiSkyhook", "SemiSkyhookSettings", "SemiGroundhook", "SemiSkyhookADD",
           "SkyhookADDSettings", "ClippedOptimal", "ClippedOptimalSettings", "SEMI_ACTIVE"]


@dataclass(frozen=True, config=STRICT)
class SemiFixedSettings:
    """``[controllers.semi_fixed]``."""

    voltage: NonNegative = 0.0
    """The constant voltage command [V], in [0, v_max]."""


@dataclass(frozen=True, config=STRICT)
class SemiSkyhookSettings:
    """``[controllers.semi_skyhook]``."""

    gain: Positive = 2500.0
    """Skyhook damping c_sky of the desired tension F* = c_sky vb [N s/m]."""


@dataclass(frozen=True, config=STRICT)
class SkyhookADDSettings:
    """``[controllers.semi_sh_add]``."""

    crossover_frequency: Positive = 2.0
    """alpha/(2 pi) [Hz]: below it the body's motion is handled by skyhook's condition, above it by ADD's."""


@dataclass(frozen=True, config=STRICT)
class ClippedOptimalSettings:
    """``[controllers.semi_clipped_optimal]``: the LQR of the desired force, on the design model."""

    Q: NonNegative | tuple[NonNegative, ...] | None = None
    """State weight on the design model's mechanical states (x1, x2, v1, v2 for the quarter-car): a scalar or the diagonal, in 1/((SI unit)**2 s); when omitted, body_velocity_weight on the body's velocity above each corner (a comfort design)."""
    R: Positive = 1e-4
    """Weight on the desired force [1/(N**2 s)]."""

    body_velocity_weight: Positive = 1e4
    """Weight on each corner's body velocity when Q is omitted [1/((m/s)**2 s)]."""


class MRCorners:
    """The MR damper of each corner of a model, and the per-corner signals the laws read.

    Raises :class:`ConfigError` (``suspension.elements``) unless every corner's suspension has an
    ``mr_damper`` element, the element that takes the corner's input.
    """

    def __init__(self, model, what: str):
        if not model.offers("corners") or not hasattr(model, "suspensions"):
            raise ConfigError("model.kind", f"{what} needs a car with corners of force elements, got {model.name}")
        self.model = model
        self.elements, self.iq, self.packs = [], [], []
        for c, suspension in enumerate(model.suspensions):
            names = [e.name for e in suspension.elements]
            mr = [e for e in suspension.elements if e.name == "mr_damper"]
            if not mr:
                raise ConfigError("suspension.elements", f"{what} commands an MR damper's voltage: every corner's "
                                                         f"suspension needs an 'mr_damper' element; it has {names}")
            element = mr[0]
            suffix = model.corner_state_suffixes[c]
            self.elements.append(element)
            self.iq.append(model.state_index(f"mr_y{suffix}"))
            self.packs.append(np.array(element.pack()))
        self.v_max = np.array([e.params.v_max for e in self.elements])
        self.C = np.ascontiguousarray(model.deflection_matrix())
        self.V = np.ascontiguousarray(model.body_velocity_matrix())
        self._f = np.empty(model.n_states)
        self._u0 = np.zeros(model.n_inputs)

    def signals(self, z: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
        """Per corner, shape (n_corners,) each: ``d, dd, vb, ab, vw, F, F0, F1`` (module docstring) at
        state ``z`` and road inputs ``w``."""
        m = self.model
        # the accelerations do not depend on the command (it only drives the voltage filter)
        m.rhs(z, self._u0, w, m.p, self._f)
        d, dd = self.C @ z, self.C @ self._f
        vb, ab = self.V @ z, self.V @ self._f
        n = len(self.elements)
        F, F0, F1 = np.empty(n), np.empty(n), np.empty(n)
        q = z.copy()
        for c, (e, iq, p) in enumerate(zip(self.elements, self.iq, self.packs)):
            F[c] = e.force(d[c], dd[c], 0.0, z, iq, p, 0)
            q[iq + 2] = 0.0
            F0[c] = e.force(d[c], dd[c], 0.0, q, iq, p, 0)
            q[iq + 2] = self.v_max[c]
            F1[c] = e.force(d[c], dd[c], 0.0, q, iq, p, 0)
            q[iq + 2] = z[iq + 2]
        return {"d": d, "dd": dd, "vb": vb, "ab": ab, "vw": vb - dd, "F": F, "F0": F0, "F1": F1}


def force_to_voltage(target, F0, F1, v_max):
    """The voltage of the secant ``F0 + (F1 - F0) v/v_max`` that gives ``target``, clipped to ``[0, v_max]``
    (0 where ``F1 = F0``)."""
    span = F1 - F0
    safe = np.where(span == 0.0, 1.0, span)
    return np.where(span == 0.0, 0.0, np.clip(v_max * (target - F0) / safe, 0.0, v_max))


class SemiActivePolicy(SampledPolicy):
    """``v_k = law(signals at z_k)`` per corner, clipped to ``[0, v_max]``, held over step ``k``.

    ``law(s, z)`` takes the :meth:`MRCorners.signals` ``s`` (and the state) and returns the voltages
    (n_corners,); :meth:`SampledPolicy.run` runs it every step.
    """

    def __init__(self, name: str, law, info: dict | None = None):
        super().__init__(name, 1, info)
        self.law = law
        self.corners: MRCorners | None = None

    def reset(self, plant) -> None:
        # the plant's damper, not the design model's: the law measures the car it runs on
        self.corners = MRCorners(plant.model, f"controller {self.name!r}")
        self._W = plant.W
        self._limit = plant.u_box[1]  # the driver's v_max, or a lower actuator limit

    def act(self, k: int, t: float, z: np.ndarray) -> np.ndarray:
        s = self.corners.signals(z, self._W[2 * k])
        return np.clip(self.law(s, z), 0.0, self._limit)


class _SemiActive(Controller):
    """A rule-based semi-active law: :meth:`law` gives ``law(s, z) -> voltages`` for a designed problem."""

    requires = ("corners",)

    @classmethod
    def supports(cls, model) -> bool:
        """The capabilities of ``requires``, and an ``mr_damper`` in every corner's suspension."""
        suspensions = getattr(model, "suspensions", ())
        return (super().supports(model) and bool(suspensions)
                and all(any(e.name == "mr_damper" for e in s.elements) for s in suspensions))

    def law(self, problem, corners: MRCorners):
        raise NotImplementedError

    def design(self, problem, cache=None):
        self.check_supported(problem.model)
        corners = MRCorners(problem.model, f"controller {self.name!r}")
        return SemiActivePolicy(self.name, self.law(problem, corners), self.info(problem, corners))

    def info(self, problem, corners) -> dict:
        return {"v_max": corners.v_max.tolist()}


class SemiSoft(_SemiActive):
    name, label = "semi_soft", "MR passive soft (0 V)"

    def law(self, problem, corners):
        zero = np.zeros(len(corners.elements))
        return lambda s, z: zero


class SemiHard(_SemiActive):
    name, label = "semi_hard", "MR passive hard (v_max)"

    def law(self, problem, corners):
        v_max = corners.v_max
        return lambda s, z: v_max


class SemiFixed(_SemiActive):
    name, label = "semi_fixed", "MR fixed voltage"
    Settings = SemiFixedSettings

    def law(self, problem, corners):
        volts = self.settings.voltage
        if np.any(volts > corners.v_max):
            raise ConfigError(f"controllers.{self.name}.voltage",
                              f"must lie in [0, v_max] = [0, {corners.v_max.min():g}] V, got {volts:g}")
        fixed = np.full(len(corners.elements), volts)
        return lambda s, z: fixed


class SemiSkyhookOnOff(_SemiActive):
    name, label = "semi_skyhook_on_off", "MR on-off skyhook"

    def law(self, problem, corners):
        v_max = corners.v_max
        return lambda s, z: np.where(s["vb"] * s["dd"] > 0.0, v_max, 0.0)


class SemiSkyhook(_SemiActive):
    name, label = "semi_skyhook", "MR continuous skyhook"
    Settings = SemiSkyhookSettings

    def law(self, problem, corners):
        gain, v_max = self.settings.gain, corners.v_max

        def law(s, z):
            wanted = force_to_voltage(gain * s["vb"], s["F0"], s["F1"], v_max)
            return np.where(s["vb"] * s["dd"] > 0.0, wanted, 0.0)
        return law


class SemiGroundhook(_SemiActive):
    name, label = "semi_groundhook", "MR on-off groundhook"

    def law(self, problem, corners):
        v_max = corners.v_max
        # the wheel force -c vw is the tension -c vw: achievable when -vw dd > 0
        return lambda s, z: np.where(s["vw"] * s["dd"] < 0.0, v_max, 0.0)


class SemiSkyhookADD(_SemiActive):
    name, label = "semi_sh_add", "MR skyhook-ADD"
    Settings = SkyhookADDSettings

    def law(self, problem, corners):
        alpha, v_max = 2.0 * math.pi * self.settings.crossover_frequency, corners.v_max

        def law(s, z):
            vb, ab, dd = s["vb"], s["ab"], s["dd"]
            below = ab * ab - alpha * alpha * vb * vb <= 0.0
            on = np.where(below, vb * dd > 0.0, ab * dd > 0.0)
            return np.where(on, v_max, 0.0)
        return law


class ClippedOptimal(_SemiActive):
    name, label = "semi_clipped_optimal", "MR clipped-optimal (LQR)"
    requires = ("corners", "linearisation")
    Settings = ClippedOptimalSettings

    def gain(self, problem) -> np.ndarray:
        """``K`` (n_corners, nz): the desired tension ``F* = K z`` of the LQR on the design model."""
        model = problem.model
        design = design_model(model)
        A, B, T = design.reduced_linearisation()
        names = design.mechanical_states
        s = self.settings
        key = f"controllers.{self.name}"
        if s.Q is None:
            V = design.body_velocity_matrix() @ T  # the body velocities on the design's states q
            Q = s.body_velocity_weight * V.T @ V
        else:
            Q = _diag(s.Q, A.shape[0], f"{key}.Q")
        R = s.R * np.eye(B.shape[1])
        try:
            Kq = lqr_gain(A, B, Q, R)
        except (np.linalg.LinAlgError, ValueError) as error:
            raise ConfigError(f"{key}.Q", f"the Riccati equation has no stabilising solution ({error})") from None
        rho = np.abs(np.linalg.eigvals(sampled_closed_loop(A, B, Kq, problem.dt))).max()
        if rho >= 1.0:
            raise ConfigError("horizon.dt", f"the LQR loop held over dt = {problem.dt:g} s is unstable "
                                            f"(spectral radius {rho:.4f}); raise {key}.R")
        K = np.zeros((model.n_inputs, model.n_states))
        for j, name in enumerate(names):
            K[:, model.state_index(name)] = Kq[:, j]  # the actuator's u = -Kq q is the tension -u = Kq q
        return K

    def law(self, problem, corners):
        K, v_max = self.gain(problem), corners.v_max
        self._K = K

        def law(s, z):
            F = s["F"]
            return np.where((K @ z - F) * F > 0.0, v_max, 0.0)
        return law

    def info(self, problem, corners):
        return super().info(problem, corners) | {"gain": self._K.ravel().tolist()}


def design_model(model):
    """The car ``model`` with an ideal ``actuator`` in place of each corner's ``mr_damper`` (its other
    elements kept): the force-input model the clipped-optimal design plans on."""
    from ..elements import SuspensionParams

    params = model.suspension
    elements = tuple("actuator" if e == "mr_damper" else e for e in (params.elements or model.default_elements))
    parameters = {k: v for k, v in (params.parameters or {}).items() if k != "mr_damper"} or None
    sections = {name: getattr(model, name) for name in model.sections if name != "suspension"}
    return type(model)(**sections, suspension=SuspensionParams(elements=elements, parameters=parameters))


#: The semi-active controllers, in the order of a comfort ladder.
SEMI_ACTIVE = (SemiSoft, SemiHard, SemiFixed, SemiSkyhookOnOff, SemiSkyhook, SemiGroundhook, SemiSkyhookADD,
               ClippedOptimal)

for _cls in SEMI_ACTIVE:
    register_controller(_cls)
