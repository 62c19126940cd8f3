from glob import glob

from setuptools import find_packages, setup

package_name = 'fma_sim_camera'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*')),
        ('share/' + package_name + '/scenarios', glob('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Visual Grasping Maintainers',
    maintainer_email='grasp-maintainers@example.org',
    description=(
        'Simulated FMA gripper world and camera node (simulator, V4L2 device or video '
        'file source).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'camera = fma_sim_camera.camera_node:main',
        ],
    },
)
