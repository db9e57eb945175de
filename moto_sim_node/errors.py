"""Exceptions raised by the moto_sim_node nodes."""

__all__ = ['EnvelopeRefusal', 'MotoSimNodeError', 'StartupError']


class MotoSimNodeError(Exception):
    """Base class of every moto_sim_node error."""


class StartupError(MotoSimNodeError):
    """A node cannot start: a parameter is invalid. The message names the parameter."""

    def __init__(self, parameter: str, problem: str):
        """Build the message ``parameter '<parameter>': <problem>``."""
        self.parameter = parameter
        self.problem = problem
        super().__init__(f'parameter {parameter!r}: {problem}')


class EnvelopeRefusal(StartupError):
    """The reference leaves the bike's operating envelope (the node exits with status 2)."""

    exit_code = 2
