# @package _global_
# CartPole-v1: config.yaml's own settings
