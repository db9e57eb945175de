"""
ROS-free decisions of the nodes: what a node does, apart from how it talks ROS.

- :mod:`~moto_sim_node.logic.supervisor`: the controller's arming, stop, fall and fault states;
- :mod:`~moto_sim_node.logic.health`: sensor and actuator health from the bike's own streams;
- :mod:`~moto_sim_node.logic.fault_injection`: the driver emulator's fault schedule;
- :mod:`~moto_sim_node.logic.scenario`: scenario files, loaded and checked before any node runs.

The submodules are imported by name; none imports rclpy.
"""

__all__ = ['fault_injection', 'health', 'scenario', 'supervisor']
