from glob import glob

from setuptools import find_packages, setup

package_name = 'lifespan_policy'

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
        "SAC with Adaptive Reward Normalization, the paper's baselines, and "
        'the learner and policy nodes.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'lifespan-train = lifespan_policy.runner:main',
            'learner_node = lifespan_policy.learner_node:main',
            'policy_node = lifespan_policy.policy_node:main',
            'lifespan-evaluate = lifespan_policy.evaluate:main',
            'lifespan-report = lifespan_policy.report:main',
        ],
    },
)
