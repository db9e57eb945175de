"""
moto_sim_node: the ROS 2 side of the riderless bike (nodes, message conversion, bag tools).

Each executable (README, "Topic contract") is one module with a ``main()``, started either by
``ros2 run moto_sim_node <exe>`` or by ``python -m moto_sim_node.<module>`` in the virtualenv.
The plant and the controllers live in the ROS-free packages moto_dynamics and moto_control.

Importing the package installs the SIGINT handler of
:func:`moto_sim_node.runtime.interrupts.install_sigint_handler` (SIGINT stops an executable
even when it was started with SIGINT ignored, and never lands inside a C extension's
import) and the Ctrl-C hooks of :func:`moto_sim_node.runtime.cli.install_interrupt_hooks`
(no traceback when Ctrl-C lands in an executable's imports or in numba's compiler); both act
only when the running program is one of this package's executables.
"""

from .runtime.cli import install_interrupt_hooks
from .runtime.interrupts import install_sigint_handler

__all__ = []

install_sigint_handler()
install_interrupt_hooks()
