from glob import glob

from setuptools import find_packages, setup

package_name = 'mission_planner'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['policies/*.npz']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # `ros2 run` looks in lib/<package>; pip puts console scripts in bin only, so the
        # executables are also shipped as wrapper scripts there.
        ('lib/' + package_name, ['scripts/planner', 'scripts/mission']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Mission Planner Maintainers',
    maintainer_email='maintainer@example.com',
    description='Learned multi-robot task allocation: Q-learning, policies, planner node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={'console_scripts': [
        'planner = mission_planner.planner_node:main',
        'mission = mission_planner.mission_main:main',
        'mission-planner = mission_planner.cli:main',
    ]},
)
