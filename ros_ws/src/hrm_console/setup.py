"""Package setup: ament_python, executables installed under lib/hrm_console for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_console'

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
        'Operator console of the HRM ground test rig: loads a scenario and commands '
        'the rig over the UDP link.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'console = hrm_console.console_node:main',
        ],
    },
)
