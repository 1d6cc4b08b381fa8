from setuptools import find_packages, setup

package_name = 'mission_common'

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
    maintainer='Mission Planner Maintainers',
    maintainer_email='maintainer@example.com',
    description='Shared mission domain (mission, costs, progress, motion) and node helpers.',
    license='Apache-2.0',
    tests_require=['pytest'],
)
