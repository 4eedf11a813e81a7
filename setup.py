# Installed by catkin_python_setup(); do not run directly.
from setuptools import setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=['subt_scoring', 'subt_scoring.sim', 'subt_scoring.coding'],
    package_dir={'': 'src'},
))
