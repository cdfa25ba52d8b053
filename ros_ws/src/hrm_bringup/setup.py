"""Package setup: ament_python, executables installed under lib/hrm_bringup for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_bringup'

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
        'Bring-up of the whole HRM ground test node graph as separate processes, and '
        'the simulated clock.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_clock = hrm_bringup.sim_clock_node:main',
            'bringup = hrm_bringup.bringup:main',
            'batch = hrm_bringup.batch:main',
            'on_host = hrm_bringup.on_host:main',
        ],
    },
)
