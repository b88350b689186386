# @package _global_
# The default `dvc repro` on a laptop.
profile_name: small
