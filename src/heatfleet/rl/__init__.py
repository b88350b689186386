"""The RL robot path follower (seed §5.3): Double DQN on stable-baselines3."""
