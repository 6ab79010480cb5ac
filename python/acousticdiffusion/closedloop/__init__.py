"""The closed loop around a simulated robot, above ``dataset``: the world (the dataset's ODAS model run
chunk by chunk from the robot's actual poses, ``world``), the pure-pursuit path follower
(``follower``), the simulated robot of the demo (``robot``: paths in, odometry and ODAS hops out) and
the ``odas-emulate`` command (``emulate_cli``: a capture, or ``--simulate SEED``). The runtime core
closes the loop from the other side (eval's closed-loop trials, the demo)."""
