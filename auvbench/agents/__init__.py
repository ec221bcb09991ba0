"""auvbench.agents: PPO agents (stable-baselines3)."""
