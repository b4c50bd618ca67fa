from glob import glob

from setuptools import find_packages, setup

package_name = 'lifespan_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Lifespan tools maintainers',
    maintainer_email='maintainers@lifespan-tools.invalid',
    description=(
        'pybullet UR5e with a tool, the Object-Moving and Door-Opening tasks, '
        'and the sim and hardware nodes.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = lifespan_sim.sim_node:main',
            'hardware_node = lifespan_sim.hardware_node:main',
            'lifespan-calibrate = lifespan_sim.hardware.calibrate:main',
        ],
    },
)
