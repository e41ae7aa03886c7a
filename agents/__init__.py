"""Stable-Baselines3 agents trained on FlexArm-v0: issue 5."""
