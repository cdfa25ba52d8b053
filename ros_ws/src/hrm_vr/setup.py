"""Package setup: ament_python, executables installed under lib/hrm_vr for ros2 run."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hrm_vr'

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
        'Simulation notebook VR: end camera (640 x 480, 32 deg), wireframe overlay of '
        'the virtual model at the target state, live 3-D viewer, vision baseline.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'end_camera = hrm_vr.end_camera_node:main',
            'vr_overlay = hrm_vr.vr_overlay_node:main',
            'vr_viewer = hrm_vr.viewer_node:main',
            'vision_target = hrm_vr.vision_node:main',
        ],
    },
)
