from glob import glob

from setuptools import find_packages, setup

package_name = 'task_server'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # `ros2 run` looks in lib/<package>; pip puts console scripts in bin only, so the
        # executables are also shipped as wrapper scripts there.
        ('lib/' + package_name, ['scripts/task_server']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/missions', glob('config/missions/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Mission Planner Maintainers',
    maintainer_email='maintainer@example.com',
    description='Task server node: owns the tasks, publishes task poses, costs and status.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [
        'task_server = task_server.task_server_node:main',
    ]},
)
