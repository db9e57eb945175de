"""
Helpers shared by the test modules (no tests here; pytest collects none of these files).

- :mod:`helpers.ros`: the repository, the environment of a tool subprocess, starting and
  stopping executables (a process group each), polling, nodes in their own rclpy context;
- :mod:`helpers.bags`: synthetic bags written with rosbags' own writer, the circle run with
  known answers;
- :mod:`helpers.sim`: the probe that collects every sim_node output (and answers samples);
- :mod:`helpers.controller`: sensor sample sets a controller_node takes.

test/conftest.py puts test/ on ``sys.path``, so a test module imports them as
``from helpers.ros import start_tool``.
"""
