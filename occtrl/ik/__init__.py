"""Prioritized whole-body inverse kinematics on Pinocchio models (chapter section 4.4)."""

__all__: list[str] = []
