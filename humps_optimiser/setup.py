"""Install script of humps_optimiser (ament_python)."""
from setuptools import find_packages, setup

package_name = 'humps_optimiser'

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
    description='Hump-design evaluation service and optimisation action '
                '(genetic algorithm over the hump length) on the humps pipeline.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'optimiser_node = humps_optimiser.node:main',
        ],
    },
)
