"""Exceptions raised by orthorobots.

Every exception carries the data needed to say what went wrong and what would have been valid, so the CLI can print
one line and exit with code 2.
"""

from __future__ import annotations


class OrthorobotsError(Exception):
    """Base class of every error raised on purpose by orthorobots."""


class InvalidParameter(OrthorobotsError, ValueError):
    """A parameter has a value outside what is allowed.

    Parameters
    ----------
    name : str
        Name of the parameter, as the user spells it (``"d4"``, ``"kmin"``, ``"--grid"``).
    value : object
        The rejected value.
    allowed : str
        Plain-language description of the allowed values.
    """

    def __init__(self, name: str, value: object, allowed: str) -> None:
        self.name = name
        self.value = value
        self.allowed = allowed
        super().__init__(f"{name}={value!r} is not allowed: {allowed}")


class UnknownPreset(OrthorobotsError, KeyError):
    """A preset name that does not exist; lists the presets that do."""

    def __init__(self, name: str, available: list[str]) -> None:
        self.name = name
        self.available = sorted(available)
        super().__init__(f"unknown preset {name!r}; available presets: {', '.join(self.available)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.args[0]


class StoreError(OrthorobotsError):
    """A sweep store or results file that is damaged, foreign or cannot be written; says which and why.

    Parameters
    ----------
    path : str or path-like
        The store or file.
    why : str
        What is wrong with it, as a phrase that follows the path (``"does not exist"``).
    """

    def __init__(self, path, why: str) -> None:
        self.path, self.why = str(path), why
        super().__init__(f"{path}: {why}")

    def __reduce__(self):  # raised in worker processes: travels back whole
        return type(self), (self.path, self.why)


class ServerError(OrthorobotsError, RuntimeError):
    """The meshcat server could not start (e.g. the address cannot be listened on) or stopped answering."""


class InvariantError(OrthorobotsError, RuntimeError):
    """A result broke an invariant that every correct answer satisfies (a defect, not bad input).

    The CLI prints it on one line and exits with code 1.
    """
