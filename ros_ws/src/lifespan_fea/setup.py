from glob import glob

from setuptools import find_packages, setup

package_name = 'lifespan_fea'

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
        "Tool library, plane-stress FEA, rainflow counting, Miner's rule and "
        'RUL; the estimate_rul service.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fea_node = lifespan_fea.fea_node:main',
            'lifespan-fea = lifespan_fea.cli:main',
        ],
    },
)
