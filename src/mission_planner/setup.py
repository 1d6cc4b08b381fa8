import glob
import os

from setuptools import find_packages, setup

package_name = 'mission_planner'
here = os.path.dirname(os.path.abspath(__file__))

# Executables `ros2 run` looks for in <prefix>/lib/<package>/. colcon puts the console scripts
# there (setup.cfg install_scripts); plain pip puts them in <prefix>/bin only, so the same names
# are also shipped as small wrapper scripts (scripts/<exe>) through data_files.
executables = ['planner', 'mission']
wrappers = [os.path.join('scripts', exe) for exe in executables]
for wrapper in wrappers:
    # install_data copies the file mode and pip keeps the executable bit: make sure it is set
    # even if a checkout lost it.
    path = os.path.join(here, wrapper)
    mode = os.stat(path).st_mode
    if mode & 0o111 != 0o111:
        os.chmod(path, mode | 0o111)


def files(pattern):
    return sorted(glob.glob(os.path.join(here, pattern)))


def rel(paths):
    return [os.path.relpath(p, here) for p in paths]


data_files = [
    ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
    ('share/' + package_name, ['package.xml']),
    ('lib/' + package_name, wrappers),
]
for dest, pattern in [
    ('config', 'config/*.yaml'),
    ('config/missions', 'config/missions/*.yaml'),
    ('launch', 'launch/*.launch.py'),
]:
    found = rel(files(pattern))
    if found:
        data_files.append((os.path.join('share', package_name, dest), found))

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['policies/*.npz']},
    data_files=data_files,
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='Mission Planner Maintainers',
    maintainer_email='maintainer@example.com',
    description='Learned multi-robot task allocation: Q-learning, policies, planner node.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'planner = mission_planner.planner_node:main',
            'mission = mission_planner.mission_main:main',
            'mission-planner = mission_planner.cli:main',
        ],
    },
)
