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
        """Add ``cls`` under ``cls.<key>`` (replacing a class of that name) and return it."""
        if not (isinstance(cls, type) and issubclass(cls, self.base)):
            raise TypeError(f"a {self.what} must be a subclass of {self.base.__module__}.{self.base.__qualname__}, "
                            f"got {cls!r}")
        name = getattr(cls, self.key, None)
        if not isinstance(name, str) or not name:
            raise TypeError(f"{self.what} {cls.__name__} must set {self.key!r} to its name")
        self[name] = cls
        return cls
