"""
The rosbag2 / MCAP tools of moto_sim_node: record, replay and report (README, "Bags").

- :mod:`moto_sim_node.bag.storage`: shared reading and writing on rosbags and mcap (no rclpy).
- :mod:`moto_sim_node.bag.recorder`: ``bag_recorder``, the node that writes a bag.
- :mod:`moto_sim_node.bag.player`: ``bag_player``, the node that replays one.
- :mod:`moto_sim_node.bag.report`: ``bag_report``, figures of merit from a bag (no rclpy).

Importing this package does not import rclpy; the two node modules do.
"""

from .errors import BagError, BagWriteError

__all__ = ['BagError', 'BagWriteError']
