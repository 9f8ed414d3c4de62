"""The errors drake-singular raises: one root, a ValueError, so ``except ValueError`` works.

Every message names the bad value and, where there is a fixed set, the valid choices.
"""

from __future__ import annotations

from collections.abc import Iterable


class DrakeSingularError(ValueError):
    """Root of the errors raised by drake-singular."""


class ConfigurationError(DrakeSingularError):
    """A bad argument to a constructor or function: a gain, ε, size, frame or plant."""


class InputPortError(DrakeSingularError):
    """A bad value on a system's input port at run time (the message names the port)."""


class ScenarioError(DrakeSingularError):
    """An invalid scenario or sweep spec: the message names the file and the key path."""


class UnknownNameError(DrakeSingularError):
    """A name that is not one of a fixed set: a robot, scenario, controller, singularity.

    Attributes:
        what: what kind of name it is (``"robot"``, ``"scenario"``, ...).
        name: the name given.
        known: the valid names.
    """

    def __init__(self, what: str, name: object, known: Iterable[str], *, where: str = ""):
        self.what = what
        self.name = name
        self.known = tuple(known)
        prefix = f"{where}: " if where else ""
        super().__init__(f"{prefix}unknown {what} {name!r}; known: {', '.join(self.known)}")
