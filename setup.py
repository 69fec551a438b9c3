"""
Build script of the ft_formation ament_python package.

It must not import ft_formation: the package's modules are resolved only when an
installed executable runs.
"""

from glob import glob
import os

from setuptools import find_packages
from setuptools import setup

package_name = 'ft_formation'
here = os.path.dirname(os.path.abspath(__file__))


def share_files(directory):
    """Return the data_files entry installing the files of one directory under share/."""
    files = sorted(
        os.path.relpath(path, here)
        for path in glob(os.path.join(here, directory, '*'))
        if os.path.isfile(path))
    return (os.path.join('share', package_name, directory), files)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        share_files('params'),
        share_files('params/gains'),
        share_files('msg_schemas'),
        share_files('scripts'),
    ],
    # The studies' scenarios and gains files travel with their study's code.
    package_data={'ft_formation.studies': ['*/scenarios/*.yaml', '*/scenarios/gains/*.yaml',
                                           '*/gains/*.yaml']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ft_formation developers',
    maintainer_email='ft-formation@users.noreply.github.com',
    description='Distributed fault-tolerant formation control (rclpy).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'agent = ft_formation.nodes.agent:main',
            'topology_manager = ft_formation.nodes.topology_manager:main',
            'fault_injector = ft_formation.nodes.fault_injector:main',
            'reference = ft_formation.nodes.reference:main',
            'recorder = ft_formation.nodes.recorder:main',
            'vehicles = ft_formation.nodes.vehicles:main',
            'ft-formation = ft_formation.cli:main',
        ],
    },
)
