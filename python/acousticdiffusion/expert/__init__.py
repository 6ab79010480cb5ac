"""The potential-field expert that supervises trajectories (paper Sec. IV-A; ``potential``) and the
robot's motion before a window, driven by it (``motion``)."""

from acousticdiffusion.expert.potential import ExpertConfig, preferred_target, rollout, to_robot_frame

__all__ = ["ExpertConfig", "preferred_target", "rollout", "to_robot_frame"]
