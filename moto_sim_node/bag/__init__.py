"""
The rosbag2 / MCAP tools of moto_sim_node: record, replay and report (README, "Bags").

- :mod:`~moto_sim_node.bag.reader`, :mod:`~moto_sim_node.bag.writer`,
  :mod:`~moto_sim_node.bag.metadata` and :mod:`~moto_sim_node.bag.typesys`: reading, writing,
  metadata and message types on rosbags and mcap (no rclpy), split as rosbags splits rosbag2.
- :mod:`moto_sim_node.bag.recorder`: ``bag_recorder``, the node that writes a bag.
- :mod:`moto_sim_node.bag.player`: ``bag_player``, the node that replays one.
- :mod:`moto_sim_node.bag.report`: ``bag_report``, figures of merit from a bag (no rclpy).

Importing this package does not import rclpy; the two node modules do.
"""

from .errors import BagError, BagWriteError

__all__ = ['BagError', 'BagWriteError']
