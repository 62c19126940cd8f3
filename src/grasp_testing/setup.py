from glob import glob

from setuptools import find_packages, setup

package_name = 'grasp_testing'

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
        'Test harness of the visual grasping workspace: in-process rclpy graphs and '
        'installed executables started as processes.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'talker = grasp_testing.harness_nodes:talker_main',
            'echo = grasp_testing.harness_nodes:echo_main',
        ],
        'pytest11': [
            'grasp_testing = grasp_testing.pytest_plugin',
        ],
    },
)
