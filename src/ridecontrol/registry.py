"""Open registries: name -> class, filled by ``register`` calls (as scipy's ``solve_ivp`` METHODS).

Models, roads, controllers and optimisers each have one; a new one defined anywhere (a
user's module, a test file) becomes available by name with one call.
"""

from __future__ import annotations

__all__ = ["Registry"]


class Registry(dict):
    """A dict from name to class (or to instance), with :meth:`register` to add one (usable as a class decorator).

    Parameters
    ----------
    what : str
        What it holds, for messages ("model").
    base : type
        Every registered class must derive from it.
    key : str
        The class attribute holding its name.
    instances : bool
        Whether it holds instances of ``base`` (e.g. a sweep's work types) rather than subclasses.
    """

    def __init__(self, what: str, base: type, key: str = "name", instances: bool = False):
        super().__init__()
        self.what, self.base, self.key, self.instances = what, base, key, instances

    def register(self, cls):
        """Make ``cls`` available by its name and return it (usable as a class decorator).

        The name is the attribute this registry keys on: ``name`` for a model (its
        ``[model] kind``), a controller (``[controllers] names``, ``--controllers``), an
        optimiser (``--method``) and a sweep's work type (``[work] kind``), ``kind`` for a road
        (``[road] kind``). One registered under a name already taken replaces the earlier one.
        ``cls`` must derive from the registry's base class (be an instance of it, for a registry
        of instances) and set its name, else :class:`TypeError`.
        """
        if self.instances and not isinstance(cls, self.base):
            raise TypeError(f"a {self.what} must be a {self.base.__module__}.{self.base.__qualname__}, got {cls!r}")
        if not self.instances and not (isinstance(cls, type) and issubclass(cls, self.base)):
            raise TypeError(f"a {self.what} must be a subclass of {self.base.__module__}.{self.base.__qualname__}, "
                            f"got {cls!r}")
        name = getattr(cls, self.key, None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"{self.what} {getattr(cls, '__name__', cls)!r} must set {self.key!r} to its name")
        self[name] = cls
        return cls
