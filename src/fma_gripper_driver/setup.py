from glob import glob

from setuptools import find_packages, setup

package_name = 'fma_gripper_driver'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Visual Grasping Maintainers',
    maintainer_email='grasp-maintainers@example.org',
    description=(
        'Driver for the valve board of an FMA (flexible micro actuator) pneumatic '
        'gripper, and a board emulator.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'driver = fma_gripper_driver.driver_node:main',
            'fake_valve_board = fma_gripper_driver.emulator.fake_valve_board:main',
        ],
    },
)
