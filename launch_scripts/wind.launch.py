"""Paper fig. 8: the wind scene and wind_gust blowing a gust that rises, holds and falls.

Built from launch_scripts/description.py, as is `flame-sim-launch wind`
(the launcher that needs no ROS install).
"""
import os
import sys


def generate_launch_description():
    try:
        from launch_scripts._launch_file import launch_description
    except ImportError:  # run from a source tree: the package sits next to this file
        sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        from launch_scripts._launch_file import launch_description
    return launch_description("wind")
