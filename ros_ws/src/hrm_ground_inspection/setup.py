"""Package setup: ament_python; executables go to lib/hrm_ground_inspection for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_ground_inspection'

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
        'Ground inspection equipment: 1553B ground-bus controller, UDP relay to the '
        'simulation notebook, and MCAP recorder.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ground_inspection = hrm_ground_inspection.ground_inspection_node:main',
            'compare_bags = hrm_ground_inspection.bag_compare:main',
        ],
    },
)
