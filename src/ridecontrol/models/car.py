"""Cars: models whose corners carry a suspension of force elements (:mod:`ridecontrol.elements`).

A car's file holds its mechanics (masses, tyres, geometry) as template functions in plain
Python that call the suspension's sums (``suspension_force``, ``suspension_rates``, ...);
:func:`ridecontrol.elements.compile.compiled` compiles them once per composition of elements.
Every corner has the same elements, with its own parameter values. The state is the car's
mechanical states, then each corner's suspension states (named with the corner's suffix).
"""

from __future__ import annotations

import numpy as np

from ..elements import ELEMENTS, Suspension, SuspensionParams
from ..elements.compile import compiled, plain_module
from .base import Model

__all__ = ["Car"]


class Car(Model):
    """Base class of the cars (see the module docstring).

    Subclasses set :attr:`mechanical_state_names` and units, :attr:`corner_state_suffixes`,
    :attr:`element_keys`, :attr:`templates` and ``_car_pack()``, whose length is the module constant
    ``_SUSPENSION`` of the car's file (each corner's packed suspension follows it).
    """

    mechanical_state_names: tuple[str, ...]
    mechanical_state_units: tuple[str, ...]
    #: appended to a suspension state's name at each corner (``s`` -> ``sf``, ``sr``)
    corner_state_suffixes: tuple[str, ...] = ("",)
    #: the paper's suspension
    default_elements = ("bouc_wen", "linear_damper", "bump_stop", "actuator")
    #: element name -> {its parameter: the car's dotted key, or a tuple of keys, one per corner}
    element_keys: dict[str, dict] = {}
    #: the car file's helpers that its templates call (compiled with them)
    template_helpers: tuple[str, ...] = ()
    #: compiled function -> (template in the car's file, signature name in kernels.types)
    templates = {"rhs": ("_rhs", "RHS_SIGNATURE"), "jac": ("_jac", "JAC_SIGNATURE"),
                 "vjp": ("_vjp", "VJP_SIGNATURE"), "dfdp": ("_dfdp", "DFDP_SIGNATURE")}

    def _init_suspensions(self, suspension: SuspensionParams | None):
        self.suspension = suspension or SuspensionParams()
        names = self.suspension.elements or self.default_elements
        settings = self.suspension.parameters or {}
        self.suspensions = tuple(Suspension([self._element(name, c, settings) for name in names])
                                 for c in range(len(self.corners)))
        first = self.suspensions[0]
        self.state_names = self.mechanical_state_names + tuple(
            f"{s}{suffix}" for suffix in self.corner_state_suffixes for s in first.state_names)
        self.state_units = self.mechanical_state_units + first.state_units * len(self.corners)
        car, packs = self._car_pack(), [s.pack() for s in self.suspensions]
        self._p = np.concatenate([car, *packs])
        # where each corner's suspension states start in z and its packed parameters in p
        n_mech = len(self.mechanical_state_names)
        self._corner_at = tuple((n_mech + c * first.n_states, len(car) + c * len(packs[0]))
                                for c in range(len(self.corners)))
        self.hysteresis_states = tuple(iq + j for iq, _ in self._corner_at for j in first.following_states())
        ranges = np.array([s.input_range() for s in self.suspensions], dtype=float)
        self._input_range = (ranges[:, 0].copy(), ranges[:, 1].copy())
        windows = [s.command_window() for s in self.suspensions]
        self._command_windows = None if all(w is None for w in windows) else (
            np.array([-1 if w is None else iq + w[0] for (iq, _), w in zip(self._corner_at, windows)], dtype=np.int64),
            np.array([np.inf if w is None else w[1] for w in windows]))
        self.signal_units = {**type(self).signal_units,
                             **{name: first.input_unit for name in self.input_names}}
        if first.input_unit != "N":  # an MR damper's voltage command: no actuator force
            self.signal_labels = {**type(self).signal_labels, **{
                name: self.label(name).replace("actuator force", "input") for name in self.input_names}}

    def _element(self, name: str, corner: int, settings: dict):
        cls = ELEMENTS[name]
        keys = self.element_keys.get(name)
        if keys is None:
            return cls.from_values(settings.get(name, {}), f"suspension.parameters.{name}")
        if name in settings:
            from ..errors import ConfigError

            raise ConfigError(f"suspension.parameters.{name}", f"{self.name} sets it from {sorted(set(self._keys(keys, corner).values()))}")
        values = {field: self._value(key) for field, key in self._keys(keys, corner).items()}
        return cls.from_values(values, name)

    @staticmethod
    def _keys(keys: dict, corner: int) -> dict:
        return {field: key[corner] if isinstance(key, tuple) else key for field, key in keys.items()}

    def _value(self, key: str):
        section, _, field = key.partition(".")
        return getattr(getattr(self, section), field)

    # --- compiled functions ----------------------------------------------------------------

    def template_constants(self) -> dict:
        """Compile-time constants of the templates: the columns of ``dfdp`` each corner's element parameters fill."""
        cols = []
        for c, suspension in enumerate(self.suspensions):
            row = []
            for e in suspension.elements:
                keys = self._keys(self.element_keys.get(e.name, {}), c)
                row += [self.parameters.index(keys[f]) if keys.get(f) in self.parameters else -1
                        for f in e.parameter_names()]
            cols.append(tuple(row) or (-1,))
        return {"PARAM_COLS": tuple(cols)}

    def _compiled(self, make=compiled, key="_module"):
        """The generated module, loaded on first use and kept (not pickled: a worker loads its own);
        ``make=plain_module`` gives its plain-Python twin."""
        module = self.__dict__.get(key)
        if module is None:
            helpers = {name: (name, None) for name in self.template_helpers}
            module = make(type(self).__module__, self.suspensions[0].elements, self.template_constants(),
                          helpers | self.templates)
            self.__dict__[key] = module
        return module

    def __getstate__(self):
        return {k: v for k, v in self.__dict__.items() if k not in ("_module", "_plain_module")}

    rhs = property(lambda self: self._compiled().rhs)
    jac = property(lambda self: self._compiled().jac)
    vjp = property(lambda self: self._compiled().vjp)
    dfdp = property(lambda self: self._compiled().dfdp)

    def plain(self, name: str):
        return getattr(self._compiled(plain_module, "_plain_module"), name)

    @property
    def p(self) -> np.ndarray:
        return self._p

    # --- what the suspensions give ---------------------------------------------------------

    @property
    def input_range(self) -> tuple[np.ndarray, np.ndarray]:
        """Per corner, the range of the input its suspension takes (an MR damper's: ``[0, v_max]``)."""
        return self._input_range[0].copy(), self._input_range[1].copy()

    def command_windows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Per corner, the state its input's command window is centred on (-1: none) and its half-width
        (:meth:`ridecontrol.elements.Element.command_window`); None when no corner has one."""
        return self._command_windows

    def hysteresis_gains(self):
        return tuple((self._corner_at[c][0] + j, c, g) for c, s in enumerate(self.suspensions)
                     for j, g in s.state_gains().items())

    @property
    def linear_suspension_stiffness(self) -> float:
        """Stiffness of the (first corner's) suspension linearised at rest, its hysteresis on its
        linear equivalent (the paper's: ``k2 (alpha + (1 - alpha) a)``) [N/m]."""
        return self.suspensions[0].linear_equivalent()[0]

    def element_forces(self, corner: int, d, dd, u, z) -> dict[str, np.ndarray]:
        """Each element's force at ``corner`` along a trajectory, by the element's signal name."""
        suspension = self.suspensions[corner]
        out = np.empty((len(d), len(suspension.elements)))
        iq, ip = self._corner_at[corner]
        self._compiled().element_forces(np.ascontiguousarray(d, dtype=float), np.ascontiguousarray(dd, dtype=float),
                                        np.ascontiguousarray(u, dtype=float), np.ascontiguousarray(z, dtype=float),
                                        iq, self._p, ip, out)
        forces = {e.force_signal or e.name: out[:, i] for i, e in enumerate(suspension.elements)}
        forces.setdefault("bump_stop_force", np.zeros(len(d)))  # reported without stops too, as it always was
        return forces

    def suspension_force(self, forces: dict) -> np.ndarray:
        """The suspension's force (in tension), the actuator's left out, from :meth:`element_forces`."""
        takers = {e.force_signal or e.name for e in self.suspensions[0].elements if e.input_unit is not None}
        return sum(f for name, f in forces.items() if name not in takers)
