"""catkin_python_setup() entry: the pr2_assembly library lives in src/."""

from catkin_pkg.python_setup import generate_distutils_setup
from setuptools import setup

setup(**generate_distutils_setup(packages=["pr2_assembly", "pr2_assembly.ros"], package_dir={"": "src"}))
