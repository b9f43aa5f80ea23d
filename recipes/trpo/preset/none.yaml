# @package _global_
# no preset: config.yaml's settings
