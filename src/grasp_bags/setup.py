from setuptools import find_packages, setup

package_name = 'grasp_bags'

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
        'rosbag2 bags without ros2cli: reader, writer, QoS in bags, bag_play and bag_record.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_play = grasp_bags.bag_play:main',
            'bag_record = grasp_bags.bag_record:main',
        ],
    },
)
