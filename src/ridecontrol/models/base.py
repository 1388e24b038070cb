"""The interface every dynamical model offers to the kernels, the controllers and the studies.

The kernel contract is small. A model holds its parameters, packed into a float array
``p``, and three compiled functions that the numba kernels call through first-class
function pointers (so one compiled sweep serves every model, and numba's on-disk cache
keeps it between processes):

``rhs(z, u, w, p, out)``
    writes ``dz/dt`` into ``out``.
``jac(z, u, w, p, dfdz, dfdu)``
    writes the Jacobians ``df/dz`` (nz, nz) and ``df/du`` (nz, nu).
``vjp(z, u, w, p, lam, zbar, ubar)`` (optional, for speed)
    writes the Jacobian-transpose products ``zbar = (df/dz)' lam`` (nz,) and
    ``ubar = (df/du)' lam`` (nu,). A model that supplies it gets the faster reverse
    sweep :func:`ridecontrol.kernels.adjoint`; it must agree with ``jac``.
``dfdp(z, u, w, p, out)`` (optional, for identification)
    writes ``df/dtheta`` (nz, len(parameters)) into ``out``: the derivative with respect to
    the physical parameters :attr:`Model.parameters` (configuration keys), in that order.
    The packed ``p`` may hold coefficients derived from them; ``dfdp`` differentiates
    through that packing (the chain rule is the model's business, not the kernel's).
    ``out`` may have one column fewer: a fit that leaves the last parameter alone does not
    want it (declare a costly derivative last: the Bouc-Wen exponent's ``log`` costs as much
    as the rest of ``dfdp``).

``z`` is the state, ``u`` the control, ``w`` the road inputs at that instant (for the
quarter-car ``(h, hdot)``).

Everything else a study needs, the model declares, and a study asks (:meth:`Model.offers`)
instead of reading a particular car's state names:

``corners``
    one corner per actuator: the suspension deflection and the body's vertical velocity
    above it as rows of ``z`` (:meth:`Model.deflection_matrix`,
    :meth:`Model.body_velocity_matrix`), and the outputs ``deflection<c>``,
    ``deflection_rate<c>``, ``tyre_load<c>``, ``restoring_force<c>`` per corner suffix ``c``;
``linearisation``
    the stabilisable linear model for LQR (:meth:`Model.reduced_linearisation`);
``perturbations``
    the parameters a robustness study may change (:attr:`Model.perturbations`);
``tyres``
    static tyre loads, for the road-holding metrics;
``frequency``
    how the road inputs follow from the road profile in the frequency domain
    (:meth:`Model.road_input_transfer`), for transmissibilities;
``parameters``
    the physical parameters that identification may fit (:attr:`Model.parameters`, with
    ``dfdp``), and the signals a record may measure (:meth:`Model.measurable`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from ..kernels.types import (DFDP_SIGNATURE, DFDP_TYPE, JAC_SIGNATURE, JAC_TYPE, RHS_SIGNATURE, RHS_TYPE,
                             VJP_SIGNATURE, VJP_TYPE)
from ..errors import ConfigError, UnsupportedModel

__all__ = ["Model", "Mode", "Perturbation", "Capability", "UnsupportedModel", "require", "RHS_SIGNATURE", "JAC_SIGNATURE", "VJP_SIGNATURE",
           "DFDP_SIGNATURE", "RHS_TYPE", "JAC_TYPE", "VJP_TYPE", "DFDP_TYPE"]

#: What a model may offer beyond the kernel contract (see the module docstring).
Capability = str
CAPABILITIES: tuple[Capability, ...] = ("corners", "linearisation", "perturbations", "tyres", "frequency",
                                        "parameters")

#: Units of the derived outputs, by name without the corner suffix.
OUTPUT_UNITS = {"deflection": "m", "deflection_rate": "m/s", "restoring_force": "N", "suspension_force": "N",
                "tyre_load": "N", "body_acceleration": "m/s^2", "wheel_acceleration": "m/s^2",
                "pitch_acceleration": "rad/s^2"}




def require(model, capabilities, what: str) -> None:
    """Raise :class:`UnsupportedModel` naming ``what`` unless ``model`` offers every capability."""
    missing = model.missing(capabilities)
    if missing:
        raise UnsupportedModel(what, model, missing)


@dataclass(frozen=True)
class Mode:
    """A vibration mode of a linearised model."""

    frequency_hz: float
    """Undamped natural frequency [Hz]."""
    damping_ratio: float
    """Damping ratio [-]."""


@dataclass(frozen=True)
class Perturbation:
    """Parameters a robustness study scales together, up and down.

    Attributes
    ----------
    setting : str
        Field of :class:`ridecontrol.robustness.RobustnessParams` holding the relative change.
    name : str
        Short plant name, e.g. ``"m2"`` (the plant is called ``m2+20%``).
    label : str
        In words, e.g. ``"sprung mass m2"``.
    keys : tuple of str
        Dotted configuration keys scaled by the same factor, e.g. ``("vehicle.m2",)``.
    """

    setting: str
    name: str
    label: str
    keys: tuple[str, ...]


class Model(ABC):
    """Base class of the dynamical models.

    Subclasses set the class attributes below and the compiled ``rhs`` and ``jac``
    (decorated with ``numba.njit(RHS_SIGNATURE)`` / ``numba.njit(JAC_SIGNATURE)`` and
    stored with ``staticmethod`` so that ``self.rhs`` is the compiled function itself).
    ``vjp`` (``numba.njit(VJP_SIGNATURE)``) is optional: with ``None`` the gradient takes
    :func:`ridecontrol.kernels.adjoint_dense`, which forms the dense Jacobians with ``jac``. Register the class with
    :func:`ridecontrol.register_model` to make it a configuration ``[model] kind``.
    """

    name: str
    state_names: tuple[str, ...]
    state_units: tuple[str, ...]
    input_names: tuple[str, ...]
    road_input_names: tuple[str, ...]
    #: configuration section name -> parameter class; ``__init__`` takes them by name
    sections: dict[str, type] = {}
    #: suffixes of the per-corner outputs, one corner per input (the actuator acting across that
    #: corner's suspension); ``()`` for a model without corners
    corners: tuple[str, ...] = ("",)
    #: the body's rotations whose accelerations it outputs as ``<axis>_acceleration`` [rad/s**2]
    #: ("pitch", "roll"): their ISO 2631-1 metrics are columns of every study's tables
    body_rotations: tuple[str, ...] = ()
    default_initial_state: tuple[float, ...]
    #: signals ``response_figure`` draws, one panel each; a tuple of names shares a panel
    plot_signals: tuple = ()
    #: ``(signal, road signal or None)`` per panel of the controlled-versus-uncontrolled figure;
    #: the signals are also those whose steady-state amplitudes ``reproduce`` reports
    response_panels: tuple = ()
    #: ``(x, y)`` of the hysteresis loop an identification figure draws (states or outputs); None: none
    identification_loop: tuple[str, str] | None = None
    #: units of the signals that are not states or standard outputs (inputs, road inputs), for labels
    signal_units: dict[str, str] = {}
    #: words for figure labels and legends, by signal name
    signal_labels: dict[str, str] = {}
    #: indices of the hysteresis states in ``z``; with :meth:`hysteresis_gains` they make the reduced linearisation
    hysteresis_states: tuple[int, ...] = ()
    #: parameters a robustness study may change
    perturbations: tuple[Perturbation, ...] = ()
    #: dotted configuration keys of the physical parameters, in the column order of ``dfdp``
    parameters: tuple[str, ...] = ()
    #: signals a record may measure beyond the states: name -> (c, d), the signal being
    #: ``c @ z + d @ f(z, u, w)`` (so that its parameter sensitivity follows from the states')
    measurable_outputs: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
    #: signals a record may measure that are not linear in ``z`` and ``f`` (a rig's damper force
    #: ``c1(u) ydot + k1 (x - x0)``): :meth:`nonlinear_output` gives each with its exact partials
    nonlinear_outputs: tuple[str, ...] = ()
    rhs = None
    jac = None
    vjp = None
    dfdp = None

    @property
    def n_states(self) -> int:
        return len(self.state_names)

    @property
    def n_inputs(self) -> int:
        return len(self.input_names)

    @property
    def input_range(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)``, each of shape (nu,): the values each input can take at all (a force:
        unbounded; an MR damper's voltage command: ``[0, v_max]``). The optimisers keep this box
        (within the actuator's ``|u| <= u_max``)."""
        return np.full(self.n_inputs, -np.inf), np.full(self.n_inputs, np.inf)

    def command_windows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """``(state, half_width)``, each of shape (nu,): input ``i``'s command must lie within
        ``half_width[i]`` of ``z[state[i]]`` for its actuator to follow it within its rate limit
        (``state[i] = -1``: no such limit). The receding-horizon plans keep it per stage; None: no
        input has one."""
        return None

    @property
    @abstractmethod
    def p(self) -> np.ndarray:
        """Parameters packed for the compiled functions, float64 array."""

    @abstractmethod
    def road_inputs(self, road, t: np.ndarray) -> np.ndarray:
        """Road inputs ``w`` at times ``t``, shape (len(t), len(road_input_names))."""

    def outputs(self, z: np.ndarray, u: np.ndarray, w: np.ndarray) -> dict[str, np.ndarray]:
        """Derived signals (forces, deflections, accelerations) along a trajectory; none by default."""
        return {}

    # --- declared capabilities -----------------------------------------------------------

    def deflection_matrix(self) -> np.ndarray | None:
        """Rows ``C`` (n_corners, nz) with the suspension deflection of corner ``c`` equal to ``C[c] @ z``."""
        return None

    def body_velocity_matrix(self) -> np.ndarray | None:
        """Rows (n_corners, nz): the body's vertical velocity above each corner, ``V[c] @ z`` [m/s]."""
        return None

    def tyre_load_matrices(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Rows ``(Cz, Cw)``, (n_corners, nz) and (n_corners, nw): the linear tyre's dynamic load
        ``Cz[c] @ z + Cw[c] @ w`` of each corner [N] (positive pushing the wheel up); ``None`` without tyres."""
        return None

    @property
    def static_tyre_loads(self) -> tuple[float, ...] | None:
        """Tyre load of each corner at rest [N] (for ride metrics); ``None`` for a model without tyres."""
        return None

    def road_input_transfer(self, s: np.ndarray) -> np.ndarray | None:
        """Factors ``g_i(s)`` with ``W_i(s) = g_i(s) H(s)``: each road input from the road profile ``h``.

        ``s`` complex, shape (nf,); returns shape (nw, nf), or ``None`` if the model does not say.
        """
        return None

    def offers(self, capability: Capability) -> bool:
        """Whether the model declares ``capability`` (one of :data:`CAPABILITIES`)."""
        if capability == "corners":
            return (len(self.corners) == self.n_inputs and self.deflection_matrix() is not None
                    and self.body_velocity_matrix() is not None)
        if capability == "linearisation":
            return self.offers("corners") and self.hysteresis_gains() is not None
        if capability == "perturbations":
            return bool(self.perturbations)
        if capability == "tyres":
            return self.static_tyre_loads is not None
        if capability == "frequency":
            return self.road_input_transfer(np.array([1j])) is not None
        if capability == "parameters":
            return bool(self.parameters) and self.dfdp is not None
        raise ValueError(f"unknown capability {capability!r}; capabilities are {CAPABILITIES}")

    def hysteresis_gains(self) -> tuple[tuple[int, int, float], ...] | None:
        """``(state, corner, gain)`` per hysteresis state: near equilibrium ``z[state] = gain * d_corner``
        (the law's linear equivalent); ``None`` if the model does not say.

        By default one state per corner, with the gain of the model's ``hysteresis`` law
        (``hysteresis.linear_gain``).
        """
        if not self.hysteresis_states:
            return ()
        if len(self.hysteresis_states) != len(self.corners) or not hasattr(self, "hysteresis"):
            return None
        return tuple((i, c, self.hysteresis.linear_gain) for c, i in enumerate(self.hysteresis_states))

    def missing(self, capabilities) -> list[Capability]:
        """The capabilities of ``capabilities`` that the model does not offer."""
        return [c for c in capabilities if not self.offers(c)]

    def default_state(self) -> tuple[float, ...]:
        """The default initial state: :attr:`default_initial_state` by state name, 0 for a state it
        does not name (one of a suspension the default does not have)."""
        named = dict(zip(type(self).state_names, self.default_initial_state))
        return tuple(float(named.get(name, 0.0)) for name in self.state_names)

    # --- names and units -----------------------------------------------------------------

    def state_index(self, name: str) -> int:
        try:
            return self.state_names.index(name)
        except ValueError:
            raise KeyError(f"{self.name} has no state {name!r}; states are {self.state_names}") from None

    def unit(self, name: str) -> str:
        """Unit of a state, input, road input or output; ``"-"`` if unknown."""
        if name in self.state_names:
            return self.state_units[self.state_names.index(name)]
        if name in self.signal_units:
            return self.signal_units[name]
        for suffix in self.corners:
            if suffix and name.endswith(suffix):
                name = name[: -len(suffix)]
                break
        return OUTPUT_UNITS.get(name, "-")

    def measured_loop(self, signals: dict, u, simulated, fitted=()):
        """The hysteresis loop seen in a record's measured ``signals`` (``u`` the applied force;
        ``simulated(name)`` this model's signal along the record; ``fitted`` the parameter keys the
        fit estimated): ``(x, y, label)``, or None when the model cannot tell it from what was measured."""
        return None

    def label(self, name: str) -> str:
        """Words for ``name`` in figures (the name itself unless the model says more)."""
        return self.signal_labels.get(name, name.replace("_", " "))

    # --- parameters (identification) ----------------------------------------------------

    def parameter_values(self) -> dict[str, float]:
        """The current value of each of :attr:`parameters`, by dotted key."""
        return {key: float(getattr(getattr(self, key.split(".")[0]), key.split(".")[1])) for key in self.parameters}

    def with_parameters(self, values: dict) -> "Model":
        """The same model with parameters changed by dotted key (validated), packed anew.

        Sections are the model's ``sections``, held as attributes of the same name.
        """
        from dataclasses import asdict

        from ..params import validated

        changes: dict[str, dict] = {}
        for key, value in values.items():
            section, _, name = key.partition(".")
            if section not in self.sections or not hasattr(getattr(self, section), name):
                raise ConfigError(key, f"not a parameter of {self.name}; its parameters are {list(self.parameters)}")
            changes.setdefault(section, {})[name] = float(value)
        kwargs = {section: validated(cls, section, **(asdict(getattr(self, section)) | changes.get(section, {})))
                  for section, cls in self.sections.items()}
        return type(self)(**kwargs)

    def measurable(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every signal a record may measure, name -> ``(c, d)`` with the signal ``c @ z + d @ f``:
        the states and :attr:`measurable_outputs`."""
        eye = np.eye(self.n_states)
        found = {name: (eye[i], np.zeros(self.n_states)) for i, name in enumerate(self.state_names)}
        return found | {name: (np.asarray(c, dtype=float), np.asarray(d, dtype=float))
                        for name, (c, d) in self.measurable_outputs.items()}

    def nonlinear_output(self, name: str, Z: np.ndarray, U: np.ndarray, W: np.ndarray, cols: np.ndarray):
        """One of :attr:`nonlinear_outputs` at samples of the states ``Z`` (n, nz), inputs ``U`` (n, nu) and
        road inputs ``W`` (n, nw): ``(y (n,), dy/dz (n, nz), dy/dtheta (n, len(cols)))``, ``cols`` indices into
        :attr:`parameters`. Its sensitivity along a record is then ``dy/dz S + dy/dtheta``, exact as the
        states' ``S`` are."""
        raise NotImplementedError(f"{self.name} declares no nonlinear output")

    def record_signals(self) -> tuple[str, ...]:
        """Every signal a record may measure: the states, :attr:`measurable_outputs` and
        :attr:`nonlinear_outputs`."""
        return (*self.measurable(), *self.nonlinear_outputs)

    # --- evaluation at one point ---------------------------------------------------------

    def plain(self, name: str):
        """The compiled function ``name`` (``"rhs"``, ``"jac"``, ...) as plain Python
        (:func:`ridecontrol.kernels.jit.plain`): a one-off evaluation with it compiles and loads
        nothing (a model whose compiled functions are properties gives its own)."""
        from ..kernels.jit import plain

        return plain(getattr(self, name))

    def f(self, z, u, w, plain: bool = False) -> np.ndarray:
        """``dz/dt`` at one point (Python convenience around the compiled ``rhs``; ``plain``: its
        plain-Python twin, :meth:`plain`)."""
        out = np.empty(self.n_states)
        (self.plain("rhs") if plain else self.rhs)(*(np.array(x, dtype=float) for x in (z, u, w)), self.p, out)
        return out

    def jacobians(self, z, u, w, plain: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(df/dz, df/du)`` at one point (``plain``: with the plain-Python twin of ``jac``, :meth:`plain`)."""
        A = np.empty((self.n_states, self.n_states))
        B = np.empty((self.n_states, self.n_inputs))
        (self.plain("jac") if plain else self.jac)(*(np.array(x, dtype=float) for x in (z, u, w)), self.p, A, B)
        return A, B

    def linearise(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B)`` of the model linearised about the equilibrium ``z = 0, u = 0, w = 0``; in plain
        Python, so that a linear study (``ridecontrol modal``) needs no compiled code."""
        return self.jacobians(np.zeros(self.n_states), np.zeros(self.n_inputs),
                              np.zeros(len(self.road_input_names)), plain=True)

    def reduced_linearisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stabilisable linear model on the mechanical states (docs/method.md, section 5).

        Linearised about equilibrium, a hysteresis state ``s_c`` has an uncontrollable
        eigenvalue at zero (``s_c - gain d_c`` is conserved), so no Riccati solution exists
        for the full model. Putting ``s_c = gain * d_c`` (the law's linear equivalent) on the
        other states ``q`` gives a stabilisable model.

        Returns
        -------
        A : shape (nq, nq), B : shape (nq, nu)
            ``dq/dt = A q + B u``
        T : shape (nz, nq)
            The embedding ``z = T q``; ``T' Qz T`` is a state weight ``Qz`` seen on ``q``.
        """
        if not self.offers("linearisation"):
            raise NotImplementedError(f"{self.name} declares no linearisation for LQR")
        gains = self.hysteresis_gains()
        hyst = [i for i, _, _ in gains]
        mech = [i for i in range(self.n_states) if i not in hyst]
        T = np.zeros((self.n_states, len(mech)))
        T[mech, range(len(mech))] = 1.0
        if hyst:
            C = self.deflection_matrix()[:, mech]
            for i, corner, gain in gains:
                T[i] = gain * C[corner]
        A, B = self.linearise()
        return (A @ T)[mech], B[mech], T

    @property
    def mechanical_states(self) -> tuple[str, ...]:
        """Names of the states ``q`` of :meth:`reduced_linearisation`."""
        hyst = {i for i, _, _ in self.hysteresis_gains()}
        return tuple(n for i, n in enumerate(self.state_names) if i not in hyst)

    def state_space(self, reduced: bool = False):
        """The linearised model as a python-control ``StateSpace`` (outputs: the states).

        ``reduced=True`` gives the stabilisable model of :meth:`reduced_linearisation`.
        """
        import control

        if reduced:
            A, B, _ = self.reduced_linearisation()
            names = self.mechanical_states
        else:
            (A, B), names = self.linearise(), self.state_names
        return control.ss(A, B, np.eye(len(names)), np.zeros((len(names), self.n_inputs)),
                          states=list(names), inputs=list(self.input_names), outputs=list(names))
