"""Install script of humps_sim (ament_python)."""
from setuptools import find_packages, setup

package_name = 'humps_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='humps dev',
    maintainer_email='humps@example.org',
    description='Speed-hump ride-comfort simulation: road profile, non-linear half-car, '
                'seated driver, comfort metrics, and their ROS 2 nodes.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            # Command-line front end; node executables are added here too,
            # as 'name = humps_sim.nodes.module:main'.
            'humps = humps_sim.cli:main',
            'road_node = humps_sim.nodes.road_node:main',
            'halfcar_node = humps_sim.nodes.halfcar_node:main',
            'driver_node = humps_sim.nodes.driver_node:main',
            'comfort_node = humps_sim.nodes.comfort_node:main',
            'recorder_node = humps_sim.recording.recorder_node:main',
        ],
    },
)
