"""
Messages: the contract's names, serialization and the builders the nodes share.

- :mod:`~moto_sim_node.msgs.contract`: topic and frame names (docs/interface.md);
- :mod:`~moto_sim_node.msgs.cdr`: CDR writers and readers of the per-step messages;
- :mod:`~moto_sim_node.msgs.builders`: vectors, quaternions and odometry from the cores;
- :mod:`~moto_sim_node.msgs.robot_model`: the bike's links, joints and URDF;
- :mod:`~moto_sim_node.msgs.tf_publisher`: ``/tf``, ``/tf_static`` and ``robot_description``.

The submodules are imported by name.
"""

__all__ = ['builders', 'cdr', 'contract', 'robot_model', 'tf_publisher']
