"""Package setup: ament_python, executables installed under lib/hrm_msgs_py for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_msgs_py'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='HRM ground test maintainers',
    maintainer_email='hrm-ground-test@users.noreply.github.com',
    description=(
        'MIL-STD-1553B and UDP link protocols, topic names and QoS, and the 1553B bus '
        'monitor node of the HRM ground test rig.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': ['bus_monitor = hrm_msgs_py.bus_monitor_node:main'],
    },
)
