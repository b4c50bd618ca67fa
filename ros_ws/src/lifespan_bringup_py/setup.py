from glob import glob

from setuptools import find_packages, setup

package_name = 'lifespan_bringup_py'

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
    zip_safe=True,
    maintainer='Lifespan tools maintainers',
    maintainer_email='maintainers@lifespan-tools.invalid',
    description=(
        'Orchestration of the node graph from a YAML config, the hardware trial'
        ' runner and the experiment commands.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'lifespan-bringup = lifespan_bringup_py.bringup:main',
            'lifespan-demo = lifespan_bringup_py.main_job:main',
            'lifespan-reproduce = lifespan_bringup_py.reproduce:main',
            'lifespan-trial = lifespan_bringup_py.trial_runner:main',
            'lifespan-keystore = lifespan_bringup_py.keystore:main',
        ],
    },
)
