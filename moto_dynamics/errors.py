"""Exceptions raised by moto_dynamics."""

__all__ = ['MotoDynamicsError', 'ParameterError', 'SteadyTurnError']


class MotoDynamicsError(Exception):
    """Base class of every moto_dynamics error."""


class ParameterError(MotoDynamicsError, ValueError):
    """A parameter set is invalid; the message names the key and the file."""

    def __init__(self, key: str, problem: str, source: str = '<dict>'):
        """
        Build the message ``<source>: parameter '<key>': <problem>``.

        A ``key`` in angle brackets (``'<file>'``: the file itself; ``'<missing>'``: keys
        left out) is no parameter: the message is ``<source>: <problem>``.
        """
        self.key = key
        self.source = source
        self.problem = problem
        super().__init__(f'{source}: {problem}' if key.startswith('<')
                         else f'{source}: parameter {key!r}: {problem}')


class SteadyTurnError(MotoDynamicsError, ValueError):
    """No steady turn of the plant exists (or was found) at the asked speed and curvature."""
