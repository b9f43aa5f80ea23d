# @package _global_
# MDPO on Acrobot-v1 (500-step episodes). Only the differences from config.yaml.
env:
  id: Acrobot-v1
