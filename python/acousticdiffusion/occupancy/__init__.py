"""Local occupancy: the grid type and its validation, its wire formats, robot-centric rendering and
collision checks, and the simulated 2-D lidar (docs/runtime.md "Obstacles in")."""
