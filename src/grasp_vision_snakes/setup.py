from glob import glob

from setuptools import find_packages, setup

package_name = 'grasp_vision_snakes'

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
        'Active contours (snakes) that track gripper fingers and objects in camera '
        'images, and the contact distances between them.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'snake_tracker = grasp_vision_snakes.snake_tracker_node:main',
            'contact_monitor = grasp_vision_snakes.contact_monitor_node:main',
            'track_bag = grasp_vision_snakes.track_bag:main',
        ],
    },
)
