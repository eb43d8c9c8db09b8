"""The packages' public surface: only public names in dir(), a correct __all__, one version,
py.typed."""

import importlib
import importlib.metadata
import importlib.resources
import pkgutil
import types

import pytest

PACKAGES = ["ps_envs", "ps_solvers"]


def _load(name):
    """The package with every submodule imported (so dir() shows all it can show)."""
    package = importlib.import_module(name)
    for info in pkgutil.iter_modules(package.__path__):
        importlib.import_module(f"{name}.{info.name}")
    return package


def _is_submodule(package, attr):
    value = getattr(package, attr)
    return isinstance(value, types.ModuleType) and value.__name__ == f"{package.__name__}.{attr}"


@pytest.mark.parametrize("name", PACKAGES)
def test_dir_shows_no_stray_names(name):
    package = _load(name)
    stray = [
        attr
        for attr in dir(package)
        if not attr.startswith("_") and attr not in package.__all__
        if not _is_submodule(package, attr)
    ]
    assert stray == [], f"{name} exposes names outside __all__ (import them privately): {stray}"


@pytest.mark.parametrize("name", PACKAGES)
def test_all_names_exist_once(name):
    package = _load(name)
    assert len(set(package.__all__)) == len(package.__all__)
    missing = [attr for attr in package.__all__ if not hasattr(package, attr)]
    assert missing == []
    namespace: dict = {}
    exec(f"from {name} import *", namespace)
    assert sorted(k for k in namespace if k != "__builtins__") == sorted(package.__all__)


def test_version_has_one_source():
    import ps_envs

    # pyproject.toml takes the version from ps_envs.__version__ ([tool.setuptools.dynamic])
    assert importlib.metadata.version("policy-search-gym") == ps_envs.__version__, (
        "the installed metadata differs from ps_envs.__version__: reinstall (pip install -e .)"
    )


@pytest.mark.parametrize("name", PACKAGES)
def test_packages_are_marked_typed(name):
    assert importlib.resources.files(name).joinpath("py.typed").is_file()
