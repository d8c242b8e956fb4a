# The rltsc_env Python client, installed by catkin_python_setup().
from setuptools import setup

from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(packages=["rltsc_env"], package_dir={"": "python"}))
