"""Every package's and module's ``__all__`` names what it has: ``from cagegrasp.X import *``
works for each (``cagegrasp.planner`` exported ``candidates``, which no longer existed, and
the star import raised; issue 24, item 7)."""

import importlib
import pkgutil

import pytest

import cagegrasp


def _modules(packages_only: bool) -> list[str]:
    names = ["cagegrasp"]
    for sub in ("quality", "objects", "planner"):
        pkg = importlib.import_module(f"cagegrasp.{sub}")
        names.append(pkg.__name__)
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            if info.name.rsplit(".", 1)[-1] in ("__main__", "_core"):
                continue  # a script (runs the CLI); the compiled core (no __all__ by design)
            if info.ispkg or not packages_only:
                names.append(info.name)
    names += [info.name for info in pkgutil.iter_modules(cagegrasp.__path__, "cagegrasp.")]
    return sorted({n for n in names if not n.endswith("__main__")})


PACKAGES = _modules(packages_only=True)
MODULES = _modules(packages_only=False)


def test_the_packages_are_found():
    assert {
        "cagegrasp",
        "cagegrasp.quality",
        "cagegrasp.objects",
        "cagegrasp.planner",
        "cagegrasp.planner.cli",
        "cagegrasp.planner.escape",
        "cagegrasp.planner.paper",
        "cagegrasp.planner.bench",
        "cagegrasp.planner.physics",
    } <= set(PACKAGES)


@pytest.mark.parametrize("name", PACKAGES)
def test_star_import_of_every_package(name):
    namespace: dict = {}
    exec(f"from {name} import *", namespace)  # the statement under test
    module = importlib.import_module(name)
    assert set(module.__all__) <= set(namespace)


@pytest.mark.parametrize("name", MODULES)
def test_every_module_has_what_its_all_names(name):
    module = importlib.import_module(name)
    missing = [n for n in getattr(module, "__all__", ()) if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ names {missing}, which it does not have"
