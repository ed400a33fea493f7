"""ament_python package taem_guidance: the guidance stack and its simulator.

Built by colcon into install/taem_guidance (the layout `ros2 run` expects) and
also installed editable into .venv so that .venv/bin/taem etc. work unsourced.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'taem_guidance'

DATA_FILES = [
    # Marker that makes the package visible in the ament index.
    ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
    ('share/' + PACKAGE, ['package.xml']),
]
CONFIG_FILES = sorted(glob('config/*.yaml') + glob('config/*.json'))
if CONFIG_FILES:  # an empty entry would still create an empty share/.../config
    DATA_FILES.append(('share/' + PACKAGE + '/config', CONFIG_FILES))

setup(
    name=PACKAGE,
    version='0.1.0',
    # taem_guidance, taem_sim and all their subpackages; never the tests.
    packages=find_packages(include=['taem_guidance', 'taem_guidance.*',
                                    'taem_sim', 'taem_sim.*']),
    data_files=DATA_FILES,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='TAEM guidance team',
    maintainer_email='taem-guidance@example.com',
    description='X-34 TAEM glide guidance, simulator and recorder (ROS 2 Jazzy)',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = taem_sim.ros.sim_node:main',
            'guidance_node = taem_guidance.ros.guidance_node:main',
            'recorder_node = taem_guidance.ros.recorder_node:main',
            'taem = taem_guidance.cli.main:main',
        ],
    },
)
