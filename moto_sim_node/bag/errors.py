"""Exceptions raised by the bag tools (moto_sim_node.bag)."""

__all__ = ['BagError', 'BagWriteError']


class BagError(Exception):
    """A bag is missing, unreadable or not what a tool expects; the message says which."""


class BagWriteError(BagError):
    """Writing a bag failed (disk full, I/O error); what was complete before is kept."""
