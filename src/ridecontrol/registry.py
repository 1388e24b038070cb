"""Open registries: name -> class, filled by ``register`` calls (as scipy's ``solve_ivp`` METHODS).

Models, roads, controllers and optimisers each have one; a new one defined anywhere (a
user's module, a test file) becomes available by name with one call.
"""

from __future__ import annotations

__all__ = ["Registry"]


class Registry(dict):
    """A dict from name to class, with :meth:`register` to add one (usable as a class decorator).

    Parameters
    ----------
    what : str
        What it holds, for messages ("model").
    base : type
        Every registered class must derive from it.
    key : str
        The class attribute holding its name.
    """

    def __init__(self, what: str, base: type, key: str = "name"):
        super().__init__()
        self.what, self.base, self.key = what, base, key

    def register(self, cls: type) -> type:
        """Make ``cls`` available by its name and return it (usable as a class decorator).

        The name is the class attribute this registry keys on: ``name`` for a model (its
        ``[model] kind``), a controller (``[controllers] names``, ``--controllers``) and an
        optimiser (``--method``), ``kind`` for a road (``[road] kind``). A class registered
        under a name already taken replaces the earlier one. ``cls`` must derive from the
        registry's base class and set its name, else :class:`TypeError`.
        """
        if not (isinstance(cls, type) and issubclass(cls, self.base)):
            raise TypeError(f"a {self.what} must be a subclass of {self.base.__module__}.{self.base.__qualname__}, "
                            f"got {cls!r}")
        name = getattr(cls, self.key, None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"{self.what} {cls.__name__} must set {self.key!r} to its name")
        self[name] = cls
        return cls
