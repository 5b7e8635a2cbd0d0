"""Installation script of contactpetsc.

PETSc, petsc4py and mpi4py are not listed in ``install_requires``: they must
be built against the system MPI (see README, "Installation"), which a plain
``pip install`` would not do.  ``scripts/with-env`` builds them.
"""

from setuptools import find_packages, setup


def read_version():
    namespace = {}
    with open("contactpetsc/_version.py") as stream:
        exec(stream.read(), namespace)
    return namespace["__version__"]


setup(
    name="contactpetsc",
    version=read_version(),
    description="Non-Hertzian elastic contact with PETSc: influence matrices, "
    "FFT operators, active-set solver, MPI, XDMF/VTK output",
    long_description=open("README.md").read(),
    long_description_content_type="text/markdown",
    python_requires=">=3.10",
    packages=find_packages(include=["contactpetsc", "contactpetsc.*"]),
    install_requires=["numpy>=1.24", "scipy>=1.10", "h5py>=3.8", "meshio>=5.3"],
    extras_require={
        "test": ["pytest>=7", "pytest-timeout>=2", "vtk>=9.2", "matplotlib>=3.7"],
        "figures": ["matplotlib>=3.7"],
        "bench": ["tamaas", "contactmechanics"],
    },
    entry_points={"console_scripts": ["contactpetsc = contactpetsc.cli:main"]},
)
