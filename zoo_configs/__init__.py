"""Zoo-format YAML configs, shipped inside the package as ``sb3_hopper.zoo_configs``."""
