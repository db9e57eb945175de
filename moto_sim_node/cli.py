"""
Command-line conventions of every executable (no ROS imports): exit codes, one-line errors.

Exit codes (README, "Exit codes"): a node that cannot start (bad parameter or ROS argument)
exits :data:`EXIT_STARTUP` (1) after one ``cannot start: ...`` line; a tool given bad input
(arguments, parameter, scenario, bag) exits :data:`EXIT_BAD_INPUT` (2) after one
``<tool>: error: ...`` line; a tool stopped by Ctrl-C exits :data:`EXIT_INTERRUPTED` (130)
after ``<tool>: interrupted``. :class:`ArgumentParser` is argparse with one-line errors.
The rclpy side (``rclpy.init``, spin, undeclared parameters) is :mod:`moto_sim_node.node_main`.
"""

import argparse

__all__ = ['ArgumentParser', 'EXIT_BAD_INPUT', 'EXIT_INTERRUPTED', 'EXIT_STARTUP']

#: exit code of a node that cannot start (bad parameter or ROS argument)
EXIT_STARTUP = 1
#: exit code of a tool given bad input (arguments, parameter, scenario, bag)
EXIT_BAD_INPUT = 2
#: exit code of a tool stopped by Ctrl-C (128 + SIGINT)
EXIT_INTERRUPTED = 130
#: exit code of a tool stopped by SIGTERM (128 + SIGTERM)
EXIT_TERMINATED = 143


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: ``prog: error: message (see --help)``, exit 2."""

    def error(self, message):
        """Print one line and exit with :data:`EXIT_BAD_INPUT`."""
        self.exit(EXIT_BAD_INPUT, f'{self.prog}: error: {message} (see --help)\n')
