from glob import glob

from setuptools import find_packages, setup

package_name = 'agent_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # `ros2 run` looks in lib/<package>; pip puts console scripts in bin only, so the
        # executables are also shipped as wrapper scripts there.
        ('lib/' + package_name, ['scripts/agent']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Mission Planner Maintainers',
    maintainer_email='maintainer@example.com',
    description='Simulated agents: odometry, goal following, wandering.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [
        'agent = agent_sim.agent_node:main',
    ]},
)
