"""The project's one exception hierarchy.

Every error raised on purpose by cagegrasp derives from :class:`CagegraspError`, so a caller can
catch the whole family at once; the command line turns these into one-line messages with exit
code 2.
"""


class CagegraspError(Exception):
    """Base class of every error cagegrasp raises on purpose."""


class InputError(CagegraspError, ValueError):
    """Input that cannot be used: wrong shape, non-finite number, non-physical value, ..."""


class SpecError(InputError):
    """A grasp spec (the JSON format of ``cagegrasp evaluate``) that is not valid.

    Parameters
    ----------
    message : str
        What is wrong.
    where : str, optional
        Where in the spec, as a path such as ``fingers[1].contacts[0].normal``.
    """

    def __init__(self, message: str, where: str | None = None):
        self.where = where
        self.message = message
        super().__init__(f"{where}: {message}" if where else message)


class SolverError(CagegraspError, RuntimeError):
    """A linear program ended in a state the measure cannot interpret (numerical trouble)."""
