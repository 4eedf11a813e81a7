# Installed by catkin_python_setup(); do not run directly.
from setuptools import find_packages, setup
from catkin_pkg.python_setup import generate_distutils_setup

setup(**generate_distutils_setup(
    packages=find_packages('src'),   # every package under src/, subt_scoring.bags included
    package_dir={'': 'src'},
))
