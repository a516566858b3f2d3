"""Learned-policy training and evaluation on stable-baselines3."""
