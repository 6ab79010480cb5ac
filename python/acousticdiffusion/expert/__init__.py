"""The potential-field expert that supervises trajectories (paper Sec. IV-A); see ``potential``."""

from acousticdiffusion.expert.potential import ExpertConfig, preferred_target, rollout, to_robot_frame

__all__ = ["ExpertConfig", "preferred_target", "rollout", "to_robot_frame"]
