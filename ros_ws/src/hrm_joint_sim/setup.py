"""Package setup: ament_python, executables installed under lib/hrm_joint_sim for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_joint_sim'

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
        'Joint controllers (1553B remote terminals) and the central controller '
        '(bus controller) of the HRM ground test rig.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'joint_controller = hrm_joint_sim.joint_controller_node:main',
            'central_controller = hrm_joint_sim.central_controller_node:main',
        ],
    },
)
