from glob import glob

from setuptools import find_packages, setup

package_name = 'grasp_supervisor'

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
        'Supervisor that drives a soft pneumatic gripper through touch, grasp and '
        'extraction, checking each step by vision.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'supervisor = grasp_supervisor.supervisor_node:main',
        ],
    },
)
