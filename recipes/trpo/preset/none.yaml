# @package _global_
# no preset: the env group's settings (config.yaml's where the group sets none)
