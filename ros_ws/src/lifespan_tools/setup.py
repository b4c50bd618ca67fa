from setuptools import find_packages, setup

package_name = 'lifespan_tools'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'README.md']),
        ('share/' + package_name + '/environment', ['environment/host_discovery.sh']),
    ],
    # The built-in tool files and the materials file are installed once, here, and read
    # from this one place (lifespan_tools.tool.TOOLS_DIR) by every package.
    package_data={package_name: ['data/*.yaml', 'data/tools/*.yaml']},
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='Lifespan tools maintainers',
    maintainer_email='maintainers@lifespan-tools.invalid',
    description=(
        'The tool library (tool files, materials, validation), the load-history type '
        'with its message conversions, atomic file writes and node guards; no rclpy.'
    ),
    license='Apache-2.0',
    entry_points={'console_scripts': []},
)
