"""SAC with Adaptive Reward Normalization, baselines, learner and policy nodes."""
