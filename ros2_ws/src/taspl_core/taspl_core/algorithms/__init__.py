"""The learning algorithms of the thesis and their baselines."""
