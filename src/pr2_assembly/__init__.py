"""pr2_assembly: plan and simulate a PR2 assembling furniture (ROS-free core library)."""

__version__ = "0.1.0"
