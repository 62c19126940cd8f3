from glob import glob

from setuptools import find_packages, setup

package_name = 'grasp_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Visual Grasping Maintainers',
    maintainer_email='grasp-maintainers@example.org',
    description=(
        'Bring-up of the visual grasping graph: launch file, demo, configs, run reports, '
        'the shared Fast DDS profile.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'demo = grasp_bringup.demo:main',
            'report = grasp_bringup.reporting.report:main',
            'vision_control = grasp_bringup.vision_control:main',
        ],
    },
)
