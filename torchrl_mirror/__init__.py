"""torchrl_mirror."""
