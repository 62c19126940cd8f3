from setuptools import find_packages, setup

package_name = 'grasp_runtime'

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
        'How the processes of the visual grasping workspace run and stop: the main() of '
        'every node, and installed executables as child processes that are always stopped.'
    ),
    license='Apache-2.0',
)
