"""Exceptions raised by moto_control."""

__all__ = ['ControllerError', 'EnvelopeError', 'GainError', 'InfeasibleReferenceError',
           'MotoControlError', 'ReferenceNotSmoothError', 'TrajectoryError']


class MotoControlError(Exception):
    """Base class of every moto_control error."""


class TrajectoryError(MotoControlError, ValueError):
    """A reference (path, trajectory or its parameters) is invalid; the message says why."""


class ReferenceNotSmoothError(TrajectoryError):
    """A reference is not C^4, or its stated derivatives do not match its values."""


class InfeasibleReferenceError(TrajectoryError):
    """A reference asks for more than the bike can do (roll, steer, speed or acceleration)."""


class EnvelopeError(InfeasibleReferenceError):
    """A reference leaves the bike's operating envelope (names where and which limit)."""


class ControllerError(MotoControlError):
    """A controller cannot produce a command (e.g. a singular gain or a non-finite state)."""


class GainError(ControllerError, ValueError):
    """A gain set is invalid (e.g. a characteristic polynomial that is not Hurwitz)."""
