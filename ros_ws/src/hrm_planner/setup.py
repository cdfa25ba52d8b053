"""Package setup: ament_python, executables installed under lib/hrm_planner for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_planner'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={PACKAGE: ['data/*.yaml']},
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
        'Simulation notebook: 7-DOF modified D-H model, pre-selected minimum '
        'distance index, escape-velocity IK (Pinocchio + coal), planner node.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hrm-plan = hrm_planner.cli:main',
            'hrm-check = hrm_planner.check_cli:main',
            'notebook_planner = hrm_planner.notebook_node:main',
        ],
    },
)
