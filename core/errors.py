"""Error and warning types raised by camplan's core.

Every problem caused by the user's input is a :class:`CamplanError` whose
message names what is wrong and where (parameter, file, key, byte offset), so
the CLI and the window can show it as one line without a traceback.
"""

from __future__ import annotations


class CamplanError(Exception):
    """Base class for errors caused by input the user gave. It pickles whole (its type,
    message and attributes), so that one raised in a worker process reaches the parent
    as it was raised."""

    _made_with: tuple  # what it was made with, where that is not its message alone

    def __reduce__(self):
        # an exception pickles as (type, args); these types take other arguments than
        # their one message: each keeps what it was made with
        return (type(self), getattr(self, "_made_with", self.args), self.__dict__)


class ParameterError(CamplanError, ValueError):
    """A model, field or solver parameter is invalid.

    Parameters
    ----------
    name : str
        The parameter's name as the user spells it (``camera_height``, ``grid_step``...).
    message : str
        What is wrong with it.
    """

    def __init__(self, name: str, message: str):
        self._made_with = (name, message)
        self.name = name
        super().__init__(f"{name}: {message}")


class FileFormatError(CamplanError):
    """A file cannot be read as what it claims to be.

    Parameters
    ----------
    path : str
        The file.
    message : str
        What is wrong, naming the key, line or byte offset.
    """

    def __init__(self, path, message: str):
        self._made_with = (path, message)
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")


class CamplanWarning(UserWarning):
    """Something was read or computed, but not everything: the message says what."""


class UsageError(CamplanError):
    """Command-line input that argparse accepted but that makes no sense."""
