"""
What every node of the package runs on: start, parameters, event loop, QoS, guards, health.

- :mod:`~moto_sim_node.runtime.start`: ``rclpy.init``, one ``cannot start`` line, spin, clean up;
- :mod:`~moto_sim_node.runtime.cli`: argument parsing, exit codes, Ctrl-C hooks;
- :mod:`~moto_sim_node.runtime.parameters`: the nodes' parameter tables (names, defaults,
  units, ranges; ROS-free, so scenarios are checked against the same ranges);
- :mod:`~moto_sim_node.runtime.declare`: a table declared on a node in one call;
- :mod:`~moto_sim_node.runtime.event_loop`: the wait-set loop (and rclpy's executor);
- :mod:`~moto_sim_node.runtime.qos`: the QoS profiles by role;
- :mod:`~moto_sim_node.runtime.publish_guard`: publications that fail are counted, not fatal;
- :mod:`~moto_sim_node.runtime.deadlines` and :mod:`~moto_sim_node.runtime.diagnostics`:
  deadline statistics and their diagnostics;
- :mod:`~moto_sim_node.runtime.liveness`: silent plants, restarts, two writers on a topic;
- :mod:`~moto_sim_node.runtime.demo_monitor`: the demo's progress node.

The submodules are imported by name.
"""

__all__ = ['cli', 'deadlines', 'declare', 'demo_monitor', 'diagnostics', 'event_loop',
           'liveness', 'parameters', 'publish_guard', 'qos', 'start']
