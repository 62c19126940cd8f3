from setuptools import find_packages, setup

package_name = 'grasp_common'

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
    maintainer='Visual Grasping Maintainers',
    maintainer_email='grasp-maintainers@example.org',
    description=(
        'What every package of the visual grasping workspace shares, with no ROS in it: '
        'polygon geometry, chamber names, contact pairs, stamps, QoS, DDS environment.'
    ),
    license='Apache-2.0',
)
